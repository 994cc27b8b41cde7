"""Numba kernels of the neighbour search: cell binning, Verlet pair lists, history transfer.

A candidate pair (i, j) is stored once, in the segment of its *owner* i, the larger sphere
(ties broken by the lower index): ``key(j) < key(i)`` with
``key(k) = (r_k, -k)``. The owner searches the cells within ``2·r_i + skin`` of its centre,
so a grid sized for the typical sphere does not degrade when a few spheres are 3 or 10
times larger: the large ones search further, the small ones stay in their 27 cells.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


@njit(cache=True, inline="always")
def _owns(r_i, i, r_j, j):
    return r_j < r_i or (r_j == r_i and j > i)


@njit(cache=True, inline="always")
def _cell_range(x, reach, lo, inv_h, d):
    a = int(math.floor((x - reach - lo) * inv_h))
    b = int(math.floor((x + reach - lo) * inv_h))
    if a < 0:
        a = 0
    if b > d - 1:
        b = d - 1
    return a, b


@njit(cache=True)
def active_bounds(pos, active, out_lo, out_hi):
    """Bounding box of the active spheres' centres into ``out_lo``/``out_hi`` (3,), in
    one pass (numpy's ``min(axis=0)`` on an (n, 3) array strides: ten times slower); NaN
    if a coordinate is NaN, as numpy's. Returns the number of active spheres."""
    k = 0
    nan = False
    for c in range(3):
        out_lo[c] = math.inf
        out_hi[c] = -math.inf
    for i in range(pos.shape[0]):
        if active[i]:
            k += 1
            for c in range(3):
                x = pos[i, c]
                nan |= x != x
                if x < out_lo[c]:
                    out_lo[c] = x
                if x > out_hi[c]:
                    out_hi[c] = x
    if nan:
        out_lo[:] = math.nan
        out_hi[:] = math.nan
    return k


@njit(cache=True)
def bin_spheres(pos, active, lo, inv_h, dims, axes, out_cell, out_cell_start, out_sorted):
    """Counting sort of the active spheres into a cell grid.

    The linear cell index is ``(c[a0]·d[a1] + c[a1])·d[a2] + c[a2]`` with ``axes = (a0, a1,
    a2)`` ordered slowest to fastest. Inactive spheres get cell ``n_cells`` and come last.

    Parameters
    ----------
    pos : float64 (n, 3); active : bool (n,)
    lo : float64 (3,), grid origin; inv_h : float, 1/cell size; dims : int64 (3,)
    axes : int64 (3,)
    out_cell : int64 (n,); out_cell_start : int64 (n_cells + 2,); out_sorted : int64 (n,)

    Returns
    -------
    int
        Number of binned (active) spheres.
    """
    n = pos.shape[0]
    a0, a1, a2 = axes[0], axes[1], axes[2]
    d1, d2 = dims[a1], dims[a2]
    n_cells = dims[0] * dims[1] * dims[2]
    out_cell_start[:] = 0
    for i in range(n):
        if active[i]:
            c0 = min(max(int((pos[i, a0] - lo[a0]) * inv_h), 0), dims[a0] - 1)
            c1 = min(max(int((pos[i, a1] - lo[a1]) * inv_h), 0), d1 - 1)
            c2 = min(max(int((pos[i, a2] - lo[a2]) * inv_h), 0), d2 - 1)
            c = (c0 * d1 + c1) * d2 + c2
        else:
            c = n_cells
        out_cell[i] = c
        out_cell_start[c + 1] += 1
    for c in range(n_cells + 1):
        out_cell_start[c + 1] += out_cell_start[c]
    n_binned = out_cell_start[n_cells]
    # stable fill: use the end markers as cursors, then shift back
    for i in range(n):
        c = out_cell[i]
        out_sorted[out_cell_start[c]] = i
        out_cell_start[c] += 1
    for c in range(n_cells, 0, -1):
        out_cell_start[c] = out_cell_start[c - 1]
    out_cell_start[0] = 0
    return n_binned


@njit(cache=True, inline="always")
def _visit(i, pos, radius, lo, inv_h, dims, axes, cell_start, sorted_idx, skin, out_j, start,
           limit):
    """Scan the cells around owner i; count its candidates and write those that fit below
    ``limit`` to ``out_j[start:]``. Returns the full count."""
    a0, a1, a2 = axes[0], axes[1], axes[2]
    d1, d2 = dims[a1], dims[a2]
    r_i = radius[i]
    xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
    reach = 2.0 * r_i + skin
    b0, e0 = _cell_range(pos[i, a0], reach, lo[a0], inv_h, dims[a0])
    b1, e1 = _cell_range(pos[i, a1], reach, lo[a1], inv_h, d1)
    b2, e2 = _cell_range(pos[i, a2], reach, lo[a2], inv_h, d2)
    k = 0
    for c0 in range(b0, e0 + 1):
        for c1 in range(b1, e1 + 1):
            base = (c0 * d1 + c1) * d2
            for s in range(cell_start[base + b2], cell_start[base + e2 + 1]):
                j = sorted_idx[s]
                r_j = radius[j]
                if not _owns(r_i, i, r_j, j):
                    continue
                dx = pos[j, 0] - xi
                dy = pos[j, 1] - yi
                dz = pos[j, 2] - zi
                cut = r_i + r_j + skin
                if dx * dx + dy * dy + dz * dz < cut * cut:
                    if start + k < limit:
                        out_j[start + k] = j
                    k += 1
    return k


@njit(cache=True, parallel=True)
def search_pairs(pos, radius, active, lo, inv_h, dims, axes, cell_start, sorted_idx, skin,
                 n_sb, buf_start, out_count, out_buf, out_used):
    """One cell search for all owners: counts, and candidates into per-block buffers.

    Owners are split into ``n_sb`` blocks of consecutive indices; block b writes the
    candidates (``d < r_i + r_j + skin``) of its owners one after another into
    ``out_buf[buf_start[b]:buf_start[b+1]]`` as far as they fit, and their total into
    ``out_used[b]``. ``out_count`` (n,) is exact even when a block overflows; the caller
    then sizes the blocks from ``out_used`` and searches again.
    """
    n = pos.shape[0]
    for b in prange(n_sb):
        w = buf_start[b]
        end = buf_start[b + 1]
        for i in range(b * n // n_sb, (b + 1) * n // n_sb):
            k = 0
            if active[i]:
                k = _visit(i, pos, radius, lo, inv_h, dims, axes, cell_start, sorted_idx,
                           skin, out_buf, w, end)
            out_count[i] = k
            w += k
        out_used[b] = w - buf_start[b]


@njit(cache=True, parallel=True)
def compact_pairs(n_sb, buf_start, buf, seg_start, out_j):
    """Copy the block buffers of :func:`search_pairs` into the owner segments
    ``out_j[seg_start[i]:seg_start[i+1]]``, partners sorted by index (the canonical list)."""
    n = seg_start.shape[0] - 1
    for b in prange(n_sb):
        i0 = b * n // n_sb
        i1 = (b + 1) * n // n_sb
        s0 = seg_start[i0]
        src = buf_start[b]
        for a in range(seg_start[i1] - s0):
            out_j[s0 + a] = buf[src + a]
        for i in range(i0, i1):
            for a in range(seg_start[i] + 1, seg_start[i + 1]):  # insertion sort: short
                v = out_j[a]
                c = a - 1
                while c >= seg_start[i] and out_j[c] > v:
                    out_j[c + 1] = out_j[c]
                    c -= 1
                out_j[c + 1] = v


@njit(cache=True)
def pair_spans(seg_start, pair_j, out_hist):
    """Histogram of the index distance ``|j − i|`` of the pairs (``out_hist`` (n + 1,))."""
    out_hist[:] = 0
    n = seg_start.shape[0] - 1
    for i in range(n):
        for p in range(seg_start[i], seg_start[i + 1]):
            out_hist[abs(pair_j[p] - i)] += 1


@njit(cache=True, inline="always")
def _bucket(c, j, sphere_start, n_chunks):
    """Force-loop bucket of a pair with owner in chunk c and partner j: ``k + 1`` for
    chunk k = min(c, chunk of j) when the two chunks are the same or adjacent, 0
    (leftover) else."""
    if j >= sphere_start[c]:
        if j < sphere_start[c + 1]:
            return c + 1
        if c + 2 <= n_chunks and j < sphere_start[c + 2]:
            return c + 1
        return 0
    if c >= 1 and j >= sphere_start[c - 1]:
        return c
    return 0


@njit(cache=True, inline="always")
def _run(c, i, j, pos, radius, sphere_start, n_chunks):
    """Run of a pair with owner i in chunk c and partner j in :func:`processing_order`:
    0 leftover, 1/2 backward (partner in chunk c−1) touching/not, 3/4 forward (partner in
    chunk c or c+1) touching/not."""
    k = _bucket(c, j, sphere_start, n_chunks)
    if k == 0:
        return 0
    dx = pos[j, 0] - pos[i, 0]
    dy = pos[j, 1] - pos[i, 1]
    dz = pos[j, 2] - pos[i, 2]
    rs = radius[i] + radius[j]
    apart = 1 if dx * dx + dy * dy + dz * dz >= rs * rs else 0
    return (1 if k == c else 3) + apart


@njit(cache=True, parallel=True)
def processing_order(seg_start, canon_j, pos, radius, sphere_start, n_chunks, out_pair_i,
                     out_pair_j, out_slot, out_chunk_pair_start):
    """Lay the pairs out in the order the force loop visits them.

    The canonical list (owner segments ``seg_start``, partners ``canon_j``) is sorted
    stably by bucket: first the leftover pairs (spheres more than one chunk apart), then
    chunk by chunk the pairs whose lower-chunk sphere lies in chunk k. The force loop
    streams ``[out_chunk_pair_start[k+1], out_chunk_pair_start[k+2])`` for chunk k
    (``[0, out_chunk_pair_start[1])`` for the leftover); chunk k writes only spheres of
    chunks k and k+1. ``out_slot[c]`` is the position of canonical pair c.

    Within a chunk the pairs that touch now come first, those that do not after them
    (each group in canonical order): in a packing that moves little the force loop's
    contact test then goes the same way pair after pair instead of as good as at random
    (half of the candidates touch), and is predicted. Bucket k+1 holds, in this order,
    owners in chunk k with partners in chunks k and k+1 (forward) that touch, owners in
    chunk k+1 with partners in chunk k (backward) that touch, the forward and the
    backward pairs that do not; each owner chunk writes five runs whose places follow
    from per-chunk counts: two passes in parallel over the owner chunks.

    Parameters
    ----------
    seg_start : int64 (n + 1,); canon_j : int32 (n_pairs,)
    pos : float64 (n, 3); radius : float64 (n,)
    sphere_start : int64 (n_chunks + 1,)
    out_pair_i, out_pair_j : int32 (n_pairs,); out_slot : int32 (n_pairs,)
    out_chunk_pair_start : int64 (n_chunks + 2,)
    """
    count = np.zeros((n_chunks, 5), np.int64)
    for c in prange(n_chunks):
        for i in range(sphere_start[c], sphere_start[c + 1]):
            for p in range(seg_start[i], seg_start[i + 1]):
                count[c, _run(c, i, canon_j[p], pos, radius, sphere_start, n_chunks)] += 1
    cps = out_chunk_pair_start
    cps[0] = 0
    cps[1] = 0
    for c in range(n_chunks):
        cps[1] += count[c, 0]
    for k in range(n_chunks):
        nb = count[k + 1, 1] + count[k + 1, 2] if k + 1 < n_chunks else 0
        cps[k + 2] = cps[k + 1] + count[k, 3] + count[k, 4] + nb
    at = np.empty((n_chunks, 5), np.int64)
    total = 0
    for c in range(n_chunks):
        at[c, 0] = total
        total += count[c, 0]
        bt_next = count[c + 1, 1] if c + 1 < n_chunks else 0
        at[c, 3] = cps[c + 1]
        at[c, 4] = cps[c + 1] + count[c, 3] + bt_next
        if c >= 1:
            at[c, 1] = cps[c] + count[c - 1, 3]
            at[c, 2] = cps[c] + count[c - 1, 3] + count[c, 1] + count[c - 1, 4]
        else:
            at[c, 1] = 0
            at[c, 2] = 0
    for c in prange(n_chunks):
        for i in range(sphere_start[c], sphere_start[c + 1]):
            for p in range(seg_start[i], seg_start[i + 1]):
                j = canon_j[p]
                r = _run(c, i, j, pos, radius, sphere_start, n_chunks)
                q = at[c, r]
                at[c, r] = q + 1
                out_pair_i[q] = i
                out_pair_j[q] = j
                out_slot[p] = q


@njit(cache=True, inline="always")
def _find(seg_start, pair_j, slot, owner, partner):
    """Position of pair (owner, partner) in a list laid out by :func:`processing_order`
    (binary search in the owner's canonical segment), or -1."""
    lo = seg_start[owner]
    hi = seg_start[owner + 1]
    while lo < hi:
        mid = (lo + hi) // 2
        q = slot[mid]
        v = pair_j[q]
        if v < partner:
            lo = mid + 1
        elif v > partner:
            hi = mid
        else:
            return q
    return -1


@njit(cache=True, parallel=True)
def transfer_history(pair_i, pair_j, perm, old_seg_start, old_pair_j, old_slot, old_hs,
                     old_hr, out_hs, out_hr, with_rolling):
    """Carry shear force and rolling moment of persisting pairs into the new list.

    ``perm[k]`` is the old index of the sphere now at ``k``; the old pairs are found
    through their canonical segments (``old_seg_start``, ``old_slot``). A pair whose owner
    changed (equal radii reordered) takes the history with the opposite sign (it is
    stored as acting on the owner). New pairs start from zero.
    """
    for p in prange(pair_i.shape[0]):
        oi = perm[pair_i[p]]
        oj = perm[pair_j[p]]
        sgn = 1.0
        q = _find(old_seg_start, old_pair_j, old_slot, oi, oj)
        if q < 0:
            q = _find(old_seg_start, old_pair_j, old_slot, oj, oi)
            sgn = -1.0
        for c in range(3):
            out_hs[p, c] = sgn * old_hs[q, c] if q >= 0 else 0.0
        if with_rolling:
            for c in range(3):
                out_hr[p, c] = sgn * old_hr[q, c] if q >= 0 else 0.0


@njit(cache=True)
def wall_candidates(pos, radius, active, wall_point, wall_normal, skin, out_sphere, out_wall):
    """Sphere–wall candidates: signed distance to the plane below ``r + skin``.

    Returns the number found; when it exceeds the buffer length only the count is exact
    (the caller grows the buffers and calls again).
    """
    n = pos.shape[0]
    nw = wall_point.shape[0]
    cap = out_sphere.shape[0]
    k = 0
    for i in range(n):
        if not active[i]:
            continue
        for w in range(nw):
            d = ((pos[i, 0] - wall_point[w, 0]) * wall_normal[w, 0]
                 + (pos[i, 1] - wall_point[w, 1]) * wall_normal[w, 1]
                 + (pos[i, 2] - wall_point[w, 2]) * wall_normal[w, 2])
            if d < radius[i] + skin:
                if k < cap:
                    out_sphere[k] = i
                    out_wall[k] = w
                k += 1
    return k


@njit(cache=True)
def transfer_wall_history(sphere, wall, n_wc, perm, old_sphere, old_wall, n_old, old_hs,
                          old_hr, out_hs, out_hr, with_rolling):
    """History of persisting sphere–wall contacts (old lists sorted by sphere index)."""
    inv = np.empty(perm.shape[0], dtype=np.int64)
    for k in range(perm.shape[0]):
        inv[perm[k]] = k
    # map old sphere indices to new ones, then walk both lists (each sorted by new index
    # only when no permutation happened, so use a per-sphere lookup table instead)
    first = np.full(perm.shape[0] + 1, -1, dtype=np.int64)
    for q in range(n_old - 1, -1, -1):
        first[inv[old_sphere[q]]] = q
    for p in range(n_wc):
        q = first[sphere[p]]
        found = -1
        if q >= 0:
            s_old = old_sphere[q]
            while q < n_old and old_sphere[q] == s_old:
                if old_wall[q] == wall[p]:
                    found = q
                    break
                q += 1
        for c in range(3):
            out_hs[p, c] = old_hs[found, c] if found >= 0 else 0.0
        if with_rolling:
            for c in range(3):
                out_hr[p, c] = old_hr[found, c] if found >= 0 else 0.0


@njit(cache=True, inline="always")
def _max_disp_block(b, pos, pos_ref, active, n_blocks):
    n = pos.shape[0]
    return max_disp_range(b * n // n_blocks, (b + 1) * n // n_blocks, pos, pos_ref, active)


@njit(cache=True, inline="always")
def max_disp_range(i0, i1, pos, pos_ref, active):
    """``max |x − x_ref|²`` over the active spheres ``i0 ≤ i < i1``; NaN propagates."""
    m = 0.0
    for i in range(i0, i1):
        if active[i]:
            dx = pos[i, 0] - pos_ref[i, 0]
            dy = pos[i, 1] - pos_ref[i, 1]
            dz = pos[i, 2] - pos_ref[i, 2]
            d2 = dx * dx + dy * dy + dz * dz
            if not d2 <= m:  # also propagates NaN
                m = d2
    return m


@njit(cache=True, inline="always")
def _max_of(out_block, n_blocks):
    m = 0.0
    for b in range(n_blocks):
        if not out_block[b] <= m:
            m = out_block[b]
    return m


@njit(cache=True, parallel=True)
def max_displacement_sq_parallel(pos, pos_ref, active, n_blocks, out_block):
    """``max |x − x_ref|²`` over active spheres, reduced over fixed blocks (reproducible)."""
    for b in prange(n_blocks):
        out_block[b] = _max_disp_block(b, pos, pos_ref, active, n_blocks)
    return _max_of(out_block, n_blocks)


@njit(cache=True)
def max_displacement_sq_serial(pos, pos_ref, active, n_blocks, out_block):
    """Single-thread twin of :func:`max_displacement_sq_parallel`."""
    for b in range(n_blocks):
        out_block[b] = _max_disp_block(b, pos, pos_ref, active, n_blocks)
    return _max_of(out_block, n_blocks)
