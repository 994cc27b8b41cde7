"""Numba kernels of the sphere–facet interface: facet update and one fused pass per step.

The coupled loop makes one compiled call per time step, :func:`interface_pass_serial` or
its threaded twin :func:`interface_pass_parallel`. In that call:

1. the facets follow the FE nodes (centre nodes, eq. 29; facet normals, eq. 30; averaged
   nodal normals, eq. 39) — :func:`update_facets`;
2. the candidate list is tested against its Verlet skin (:func:`list_is_stale`); if it is
   stale the call returns :data:`STATUS_REBUILD` and the caller rebuilds the list and calls
   again without the update;
3. every sphere with candidates runs its narrow phase, duplicate-contact correction and
   contact law (:func:`_sphere_rows`); the threaded twin runs the spheres in parallel;
4. the facet forces go to the FE nodes (eq. 54, :func:`scatter_nodes`), serially in the
   order of the candidate rows, and are checked for finiteness on the way.

The kernels below the threaded pass allocate nothing and are compiled without Numba's
reference counting (``_nrt=False``): every array handed to a helper that Numba inlines
(``_geometry`` takes 19) otherwise costs an atomic increment and decrement of its reference
count per call, the hottest instructions of the pass in a ``perf`` profile of the
tunnel_quick scene (``docs/performance_interface.md``). Without the runtime, code that
allocated would not compile (the threaded pass's reduction does, so it keeps it).

No write race, no dependence on the thread count: in step 3 every candidate row of a
sphere and the sphere's force and torque are written by that sphere's iteration only; the
scatter of step 4, the one place where many spheres meet (an FE node), runs on one thread
over the acting rows in a fixed order. It costs a few per cent of the pass, so per-thread
node buffers (and their zeroing and reduction) would not pay. The serial and threaded
passes give bit-identical results.
"""

from __future__ import annotations

import math

from numba import njit, prange

from geosim.dem.law import linear_contact, pair_parameters
from geosim.interface._geometry import (
    EDGE,
    SURFACE,
    VERTEX,
    closest_feature,
    facet_normal,
    facet_spin,
    smoothed_projection_n,
)

#: Tolerance on the natural coordinates for a projection to count as inside a facet.
INSIDE_TOL = 1e-10

#: Relative margin of the cheap rejection: a candidate is skipped only if the squared
#: distance from the centre to the facet's nearest point exceeds ``R² (1 + REJECT_TOL)``.
REJECT_TOL = 1e-9

#: The threaded pass splits the spheres with candidates into this many index ranges.
N_CHUNKS = 32

#: Return codes of the fused pass.
STATUS_OK, STATUS_REBUILD, STATUS_NONFINITE = 0, 1, 2

#: ``check`` argument of the fused pass: skip the skin test, apply it, rebuild regardless.
CHECK_NONE, CHECK_SKIN, CHECK_FORCE = 0, 1, 2


@njit(cache=True, _nrt=False)
def update_facets(node_ids, quads, tri, active, fe_x, fe_v, x, v, normal, out_facet_n,
                  out_facet_area2):
    """Gather FE nodes, place centre nodes (eq. 29), facet normals (eq. 30), nodal normals
    (eq. 39).

    Parameters
    ----------
    node_ids : int64 (n_loc,); quads : int64 (n_q, 4); tri : int64 (n_f, 3)
    active : bool (n_f,)
    fe_x, fe_v : float64 (n_fe, 3), m, m/s
    x, v, normal : float64 (n_loc + n_q, 3)
        Output. ``x_O = ¼ Σ x_i``, ``v_O = ¼ Σ v_i`` for centre nodes; an FE node's normal is
        the normalised sum of the unit normals of its active facets, a centre node's the
        normalised mean of its quad's four nodal normals (eq. 39).
    out_facet_n : float64 (n_f, 3); out_facet_area2 : float64 (n_f,), m²
        Output. Unit normal and ``|e1 × e2|`` of every facet (zeros if degenerate).
    """
    n_loc = node_ids.shape[0]
    for i in range(n_loc):
        k = node_ids[i]
        for d in range(3):
            x[i, d] = fe_x[k, d]
            v[i, d] = fe_v[k, d]
    for q in range(quads.shape[0]):
        o = n_loc + q
        for d in range(3):
            x[o, d] = 0.25 * (x[quads[q, 0], d] + x[quads[q, 1], d] + x[quads[q, 2], d]
                              + x[quads[q, 3], d])
            v[o, d] = 0.25 * (v[quads[q, 0], d] + v[quads[q, 1], d] + v[quads[q, 2], d]
                              + v[quads[q, 3], d])
    for i in range(normal.shape[0]):
        for d in range(3):
            normal[i, d] = 0.0
    for f in range(tri.shape[0]):
        nx, ny, nz, s2 = facet_normal(x, tri[f, 0], tri[f, 1], tri[f, 2])
        out_facet_n[f, 0] = nx
        out_facet_n[f, 1] = ny
        out_facet_n[f, 2] = nz
        out_facet_area2[f] = s2
        if not active[f]:
            continue
        for k in range(3):
            i = tri[f, k]
            if i < n_loc:
                normal[i, 0] += nx
                normal[i, 1] += ny
                normal[i, 2] += nz
    for i in range(n_loc):
        s = math.sqrt(normal[i, 0] ** 2 + normal[i, 1] ** 2 + normal[i, 2] ** 2)
        if s > 0.0:
            for d in range(3):
                normal[i, d] /= s
    for q in range(quads.shape[0]):
        o = n_loc + q
        for d in range(3):
            normal[o, d] = 0.25 * (normal[quads[q, 0], d] + normal[quads[q, 1], d]
                                   + normal[quads[q, 2], d] + normal[quads[q, 3], d])
        s = math.sqrt(normal[o, 0] ** 2 + normal[o, 1] ** 2 + normal[o, 2] ** 2)
        if s > 0.0:
            for d in range(3):
                normal[o, d] /= s


@njit(cache=True, _nrt=False)
def list_is_stale(skin, pos, pos_ref, sphere_active, sphere_active_ref, x, x_ref,
                  facet_active, facet_active_ref):
    """Verlet-skin test of the candidate list (see ``broadphase``).

    True when ``max |Δx_sphere| + max |Δx_node| > skin`` since the build (active spheres,
    all facet nodes including centre nodes), when a displacement is not finite, or when the
    activation of a sphere or a facet changed. All arrays have the shapes of the build.
    """
    for f in range(facet_active.shape[0]):
        if facet_active[f] != facet_active_ref[f]:
            return True
    ds = 0.0
    for i in range(pos.shape[0]):
        if sphere_active[i] != sphere_active_ref[i]:
            return True
        if not sphere_active[i]:
            continue
        d = ((pos[i, 0] - pos_ref[i, 0]) ** 2 + (pos[i, 1] - pos_ref[i, 1]) ** 2
             + (pos[i, 2] - pos_ref[i, 2]) ** 2)
        if d != d:
            return True
        if d > ds:
            ds = d
    dn = 0.0
    for i in range(x.shape[0]):
        d = ((x[i, 0] - x_ref[i, 0]) ** 2 + (x[i, 1] - x_ref[i, 1]) ** 2
             + (x[i, 2] - x_ref[i, 2]) ** 2)
        if d != d:
            return True
        if d > dn:
            dn = d
    return not math.sqrt(ds) + math.sqrt(dn) <= skin


@njit(cache=True, inline="always")
def _geometry(p, f, full, cx, cy, cz, r, tri, facet_edge, x, nrm, facet_n, facet_area2,
              kind, fid, cpt, cnr, delta, shp):
    """Nearest feature of facet f to the centre, contact point, normal and overlap.

    Returns True if the sphere touches that feature from the facet's front side. With
    ``full`` False (the row was not in contact at the previous step) a facet whose nearest
    point is farther than R from the centre is rejected before the smoothed projection:
    every contact point of the facet lies on it, so no feature of it can touch, and every
    facet that shares a touching feature of another facet passes (see ``docs/interface.md``).
    """
    a = tri[f, 0]
    b = tri[f, 1]
    c = tri[f, 2]
    # |gap to the facet plane| >= R (eqs. 34–35): no feature of this facet is within R, and
    # both the smoothed distance and any edge/vertex distance are at least |g|
    fx_ = facet_n[f, 0]
    fy_ = facet_n[f, 1]
    fz_ = facet_n[f, 2]
    area2 = facet_area2[f]
    g = fx_ * (cx - x[a, 0]) + fy_ * (cy - x[a, 1]) + fz_ * (cz - x[a, 2])
    if area2 == 0.0 or not abs(g) < r:
        kind[p] = 0
        fid[p] = -1
        return False
    if not full:
        _, _, m0, m1, m2 = closest_feature(x, a, b, c, cx, cy, cz)
        ex = cx - (m0 * x[a, 0] + m1 * x[b, 0] + m2 * x[c, 0])
        ey = cy - (m0 * x[a, 1] + m1 * x[b, 1] + m2 * x[c, 1])
        ez = cz - (m0 * x[a, 2] + m1 * x[b, 2] + m2 * x[c, 2])
        if ex * ex + ey * ey + ez * ez > r * r * (1.0 + REJECT_TOL):
            kind[p] = 0
            fid[p] = -1
            return False
    z1, z2, t = smoothed_projection_n(x, nrm, a, b, c, cx, cy, cz, fx_, fy_, fz_, area2)
    n0 = 1.0 - z1 - z2
    n1 = z1
    n2 = z2
    smooth = z1 >= -INSIDE_TOL and z2 >= -INSIDE_TOL and n0 >= -INSIDE_TOL
    if smooth:
        k = SURFACE
        fid[p] = f
    else:
        # nearest edge or vertex to the smoothed projection point, which lies in the
        # facet's plane (the intended eqs. 43 and 46, see docs/interface.md)
        qx = n0 * x[a, 0] + n1 * x[b, 0] + n2 * x[c, 0]
        qy = n0 * x[a, 1] + n1 * x[b, 1] + n2 * x[c, 1]
        qz = n0 * x[a, 2] + n1 * x[b, 2] + n2 * x[c, 2]
        k, loc, n0, n1, n2 = closest_feature(x, a, b, c, qx, qy, qz)
        if k == EDGE:
            fid[p] = facet_edge[f, loc]
        elif k == VERTEX:
            fid[p] = tri[f, loc]
        else:
            fid[p] = f
    kind[p] = k
    shp[p, 0] = n0
    shp[p, 1] = n1
    shp[p, 2] = n2
    px = n0 * x[a, 0] + n1 * x[b, 0] + n2 * x[c, 0]  # eq. 32
    py = n0 * x[a, 1] + n1 * x[b, 1] + n2 * x[c, 1]
    pz = n0 * x[a, 2] + n1 * x[b, 2] + n2 * x[c, 2]
    cpt[p, 0] = px
    cpt[p, 1] = py
    cpt[p, 2] = pz
    mx = n0 * nrm[a, 0] + n1 * nrm[b, 0] + n2 * nrm[c, 0]  # eq. 40
    my = n0 * nrm[a, 1] + n1 * nrm[b, 1] + n2 * nrm[c, 1]
    mz = n0 * nrm[a, 2] + n1 * nrm[b, 2] + n2 * nrm[c, 2]
    dx = cx - px
    dy = cy - py
    dz = cz - pz
    if smooth:
        s = math.sqrt(mx * mx + my * my + mz * mz)
        nx = mx / s
        ny = my / s
        nz = mz / s
        dist = dx * nx + dy * ny + dz * nz  # eq. 41: (x_C − x_P)·n_P
    elif k == SURFACE:
        # only by rounding: a projection just outside the tolerance, on the boundary
        nx = fx_
        ny = fy_
        nz = fz_
        dist = dx * nx + dy * ny + dz * nz
    else:
        # edge (eqs. 47–49) or vertex (eqs. 44–45): the normal joins P to the centre
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        if dx * mx + dy * my + dz * mz <= 0.0 or dist <= 1e-12 * r:
            dist = r  # behind the facet's front side: no edge or vertex contact
            nx, ny, nz = 0.0, 0.0, 1.0
        else:
            nx = dx / dist
            ny = dy / dist
            nz = dz / dist
    cnr[p, 0] = nx
    cnr[p, 1] = ny
    cnr[p, 2] = nz
    delta[p] = r - dist
    return r - dist > 0.0 and dist > -r


@njit(cache=True, _nrt=False)
def _sphere_range(k0, k1, cand_sphere, seg_start, cand_facet, tri, facet_edge, facet_mat,
                  facet_active, edge_valence, node_valence, x, v, nrm, facet_n, facet_area2,
                  pos, vel, angvel, radius, material, sphere_active,
                  young, ratio, tanf, beta, eta, with_rolling, dt, tol_dup,
                  hist_s, hist_r, hist_on, kind, fid, cpt, cnr, delta, shp, weight,
                  out_ff, out_fm, out_sphere_f, out_sphere_t):
    """All candidate facets of the spheres ``cand_sphere[k0:k1]``; returns their number of
    acting contacts.

    For each sphere s: rows ``seg_start[s] .. seg_start[s+1]-1`` of the per-candidate arrays
    and row s of the sphere buffers are written, nothing else. (One loop body rather than a
    call per sphere: calls of more than 30 arguments cannot be inlined by Numba.)
    """
    n_act = 0
    for k in range(k0, k1):
        s = cand_sphere[k]
        p0 = seg_start[s]
        p1 = seg_start[s + 1]
        r = radius[s]
        cx = pos[s, 0]
        cy = pos[s, 1]
        cz = pos[s, 2]
        for p in range(p0, p1):
            f = cand_facet[p]
            touch = False
            if sphere_active[s] and facet_active[f]:
                touch = _geometry(p, f, hist_on[p] != 0, cx, cy, cz, r, tri, facet_edge, x, nrm,
                                  facet_n, facet_area2, kind, fid, cpt, cnr, delta, shp)
            else:
                kind[p] = 0
                fid[p] = -1
            weight[p] = 1.0 if touch else 0.0
        # a genuine edge/vertex contact: every active facet at that feature reports it
        for p in range(p0, p1):
            if weight[p] == 0.0 or kind[p] == SURFACE:
                continue
            cnt = 0
            for q in range(p0, p1):
                if kind[q] == kind[p] and fid[q] == fid[p]:
                    cnt += 1
            need = edge_valence[fid[p]] if kind[p] == EDGE else node_valence[fid[p]]
            if cnt < need:
                weight[p] = 0.0
        # duplication number n_d (eq. 55): acting contacts at the same point
        tol2 = (tol_dup * r) ** 2
        for p in range(p0, p1):
            if weight[p] == 0.0:
                continue
            nd = 0
            for q in range(p0, p1):
                if weight[q] != 0.0:
                    dx = cpt[p, 0] - cpt[q, 0]
                    dy = cpt[p, 1] - cpt[q, 1]
                    dz = cpt[p, 2] - cpt[q, 2]
                    if dx * dx + dy * dy + dz * dz <= tol2:
                        nd += 1
            weight[p] = 1.0 / nd
        # a new contact continues the shear history of its duplicate, or of the nearest
        # contact of this sphere that has just ended (sliding across an edge)
        for p in range(p0, p1):
            if weight[p] == 0.0 or hist_on[p] != 0:
                continue
            best = -1
            bestd = r * r
            for q in range(p0, p1):
                if q == p or hist_on[q] == 0:
                    continue
                dx = cpt[p, 0] - cpt[q, 0]
                dy = cpt[p, 1] - cpt[q, 1]
                dz = cpt[p, 2] - cpt[q, 2]
                d2 = dx * dx + dy * dy + dz * dz
                if weight[q] != 0.0 and d2 > tol2:
                    continue
                if d2 < bestd:
                    bestd = d2
                    best = q
            if best >= 0:
                for d in range(3):
                    hist_s[p, d] = hist_s[best, d]
                    if with_rolling:
                        hist_r[p, d] = hist_r[best, d]
        for p in range(p0, p1):
            w = weight[p]
            if w == 0.0:
                for d in range(3):
                    hist_s[p, d] = 0.0
                    out_ff[p, d] = 0.0
                    out_fm[p, d] = 0.0
                    if with_rolling:
                        hist_r[p, d] = 0.0
                hist_on[p] = 0
                continue
            n_act += 1
            hist_on[p] = 1
            f = cand_facet[p]
            a = tri[f, 0]
            b = tri[f, 1]
            c = tri[f, 2]
            k_n, k_s, tan_phi, k_r, eta_r = pair_parameters(
                r, material[s], r, facet_mat[f], young, ratio, tanf, beta, eta)
            # contact point velocity from the facet nodes (eq. 50)
            ux = shp[p, 0] * v[a, 0] + shp[p, 1] * v[b, 0] + shp[p, 2] * v[c, 0]
            uy = shp[p, 0] * v[a, 1] + shp[p, 1] * v[b, 1] + shp[p, 2] * v[c, 1]
            uz = shp[p, 0] * v[a, 2] + shp[p, 1] * v[b, 2] + shp[p, 2] * v[c, 2]
            wfx, wfy, wfz = facet_spin(x, v, a, b, c)  # eqs. 52–53
            nx = cnr[p, 0]
            ny = cnr[p, 1]
            nz = cnr[p, 2]
            arm = r - delta[p]
            # the law's body i is the sphere, j the facet; its normal points i → j
            fn, fsx, fsy, fsz, mrx, mry, mrz = linear_contact(
                -nx, -ny, -nz, delta[p], arm, 0.0,
                ux - vel[s, 0], uy - vel[s, 1], uz - vel[s, 2],
                angvel[s, 0], angvel[s, 1], angvel[s, 2], wfx, wfy, wfz,
                k_n, k_s, tan_phi, k_r, eta_r, dt, hist_s, hist_r, p, with_rolling)
            fx = w * (fn * nx + fsx)
            fy = w * (fn * ny + fsy)
            fz = w * (fn * nz + fsz)
            out_sphere_f[s, 0] += fx
            out_sphere_f[s, 1] += fy
            out_sphere_f[s, 2] += fz
            # torque about the centre: (x_P − x_C) × F + M_r, x_P − x_C = −arm·n (eq. 13)
            out_sphere_t[s, 0] += w * (-arm * (ny * fsz - nz * fsy) + mrx)
            out_sphere_t[s, 1] += w * (-arm * (nz * fsx - nx * fsz) + mry)
            out_sphere_t[s, 2] += w * (-arm * (nx * fsy - ny * fsx) + mrz)
            out_ff[p, 0] = -fx
            out_ff[p, 1] = -fy
            out_ff[p, 2] = -fz
            out_fm[p, 0] = -w * mrx
            out_fm[p, 1] = -w * mry
            out_fm[p, 2] = -w * mrz
    return n_act


@njit(cache=True, inline="always")
def _add_node(i, fx, fy, fz, n_loc, quads, node_ids, out):
    """Add a force to local node i; a centre node's share goes ¼ to each quad node (§3.3)."""
    if i < n_loc:
        k = node_ids[i]
        out[k, 0] += fx
        out[k, 1] += fy
        out[k, 2] += fz
    else:
        q = i - n_loc
        for m in range(4):
            k = node_ids[quads[q, m]]
            out[k, 0] += 0.25 * fx
            out[k, 1] += 0.25 * fy
            out[k, 2] += 0.25 * fz


@njit(cache=True, _nrt=False)
def scatter_nodes(n_c, cand_facet, tri, quads, node_ids, x, shp, weight, ff, fm, out_node_f):
    """Distribute contact forces to FE nodes, ``F_i = N_i f`` (eq. 54).

    A rolling moment ``M`` on the facet becomes the nodal couple ``F_i = ω × r_i`` with
    ``r_i`` the node positions about their centroid and ``ω = J⁻¹ M``,
    ``J = Σ (|r_i|² I − r_i r_iᵀ)``: zero net force, moment exactly ``M``.

    Parameters
    ----------
    n_c : int; cand_facet : int64 (n_c,); tri : int64 (n_f, 3)
    quads : int64 (n_q, 4); node_ids : int64 (n_loc,)
    x : float64 (n_ext, 3); shp : float64 (n_c, 3); weight : float64 (n_c,)
    ff, fm : float64 (n_c, 3), N and N·m
    out_node_f : float64 (n_fe, 3)
        FE external force accumulator (N); each FE node sums its shares in the order of
        the candidate rows.

    Returns
    -------
    n_bad : int
        Acting rows whose facet force is not finite (0 when all is well).
    """
    n_loc = node_ids.shape[0]
    n_bad = 0
    for p in range(n_c):
        if weight[p] == 0.0:
            continue
        if not (math.isfinite(ff[p, 0]) and math.isfinite(ff[p, 1])
                and math.isfinite(ff[p, 2])):
            n_bad += 1
        f = cand_facet[p]
        for k in range(3):
            _add_node(tri[f, k], shp[p, k] * ff[p, 0], shp[p, k] * ff[p, 1],
                      shp[p, k] * ff[p, 2], n_loc, quads, node_ids, out_node_f)
        mx = fm[p, 0]
        my = fm[p, 1]
        mz = fm[p, 2]
        if mx == 0.0 and my == 0.0 and mz == 0.0:
            continue
        gx = (x[tri[f, 0], 0] + x[tri[f, 1], 0] + x[tri[f, 2], 0]) / 3.0
        gy = (x[tri[f, 0], 1] + x[tri[f, 1], 1] + x[tri[f, 2], 1]) / 3.0
        gz = (x[tri[f, 0], 2] + x[tri[f, 1], 2] + x[tri[f, 2], 2]) / 3.0
        j00 = j11 = j22 = j01 = j02 = j12 = 0.0
        for k in range(3):
            rx = x[tri[f, k], 0] - gx
            ry = x[tri[f, k], 1] - gy
            rz = x[tri[f, k], 2] - gz
            j00 += ry * ry + rz * rz
            j11 += rx * rx + rz * rz
            j22 += rx * rx + ry * ry
            j01 -= rx * ry
            j02 -= rx * rz
            j12 -= ry * rz
        det = (j00 * (j11 * j22 - j12 * j12) - j01 * (j01 * j22 - j12 * j02)
               + j02 * (j01 * j12 - j11 * j02))
        wx = ((j11 * j22 - j12 * j12) * mx + (j02 * j12 - j01 * j22) * my
              + (j01 * j12 - j02 * j11) * mz) / det
        wy = ((j02 * j12 - j01 * j22) * mx + (j00 * j22 - j02 * j02) * my
              + (j01 * j02 - j00 * j12) * mz) / det
        wz = ((j01 * j12 - j02 * j11) * mx + (j01 * j02 - j00 * j12) * my
              + (j00 * j11 - j01 * j01) * mz) / det
        for k in range(3):
            rx = x[tri[f, k], 0] - gx
            ry = x[tri[f, k], 1] - gy
            rz = x[tri[f, k], 2] - gz
            _add_node(tri[f, k], wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx,
                      n_loc, quads, node_ids, out_node_f)
    return n_bad


@njit(cache=True, _nrt=False)
def interface_pass_serial(check, skin, node_ids, quads, tri, facet_edge, facet_mat,
                          facet_active, edge_valence, node_valence, fe_x, fe_v, x, v, nrm,
                          facet_n, facet_area2, x_ref, facet_active_ref, pos_ref,
                          sphere_active_ref, cand_sphere, seg_start, cand_facet,
                          pos, vel, angvel, radius, material, sphere_active,
                          young, ratio, tanf, beta, eta, with_rolling, dt, tol_dup,
                          hist_s, hist_r, hist_on, kind, fid, cpt, cnr, delta, shp, weight,
                          out_ff, out_fm, out_sphere_f, out_sphere_t, out_node_f):
    """One time step of the interface: facet update, skin test, contacts, nodal scatter.

    Parameters
    ----------
    check : int
        :data:`CHECK_NONE`: no facet update and no skin test (the caller has just rebuilt
        the list on the updated facets); :data:`CHECK_SKIN`: update the facets from
        ``fe_x, fe_v`` and return :data:`STATUS_REBUILD` if :func:`list_is_stale`;
        :data:`CHECK_FORCE`: update the facets and return :data:`STATUS_REBUILD`.
    skin : float, m
    node_ids, quads, tri, facet_edge, facet_mat, facet_active, edge_valence, node_valence
        Facet topology (:class:`~geosim.interface.facets.Facets`).
    fe_x, fe_v : float64 (n_fe, 3), m, m/s
        FE nodal positions and velocities.
    x, v, nrm : float64 (n_ext, 3); facet_n : float64 (n_f, 3); facet_area2 : (n_f,)
        Facet work arrays, refreshed here (see :func:`update_facets`).
    x_ref, facet_active_ref, pos_ref, sphere_active_ref
        Node positions, facet activation, sphere centres and activation at the last build.
    cand_sphere : int64 (n_cs,)
        Spheres with at least one candidate, ascending.
    seg_start : int64 (n_s + 1,); cand_facet : int64 (n_c,)
        Candidate facets of sphere ``s`` are ``cand_facet[seg_start[s]:seg_start[s+1]]``.
    pos, vel, angvel : float64 (n_s, 3); radius : float64 (n_s,); material : int32 (n_s,)
    sphere_active : bool (n_s,)
    young, ratio, tanf, beta, eta : float64 (n_mat,)
        Contact material arrays shared with the DE side (facets index them by
        ``facet_mat``; see :func:`geosim.dem.law.pair_parameters`).
    with_rolling : bool; dt : float, s; tol_dup : float, -
        Contact points of one sphere closer than ``tol_dup·R`` are duplicates (eq. 55).
    hist_s, hist_r : float64 (n_c, 3); hist_on : int8 (n_c,)
        Shear force and rolling moment on the sphere, and whether the row was in contact
        at the previous step; updated in place.
    kind, fid, cpt, cnr, delta, shp : work rows (n_c,) / (n_c, 3)
        Nearest feature, its id, contact point (m), normal facet→sphere, overlap (m), N_i.
    weight : float64 (n_c,)
        Output: ``1/n_d`` for a contact that acts, 0 otherwise (eq. 55).
    out_ff, out_fm : float64 (n_c, 3)
        Output: force (N) and rolling moment (N·m) on the facet, already divided by n_d.
    out_sphere_f, out_sphere_t : float64 (n_s, 3)
        Accumulators (N, N·m).
    out_node_f : float64 (n_fe, 3)
        FE external force accumulator (N).

    Returns
    -------
    status : int
        :data:`STATUS_OK`, :data:`STATUS_REBUILD` (nothing but the facets was touched) or
        :data:`STATUS_NONFINITE` (a facet force is not finite; all buffers were written).
    n_contacts : int
        Number of acting sphere–facet contacts (rows with ``weight > 0``).
    """
    if check != CHECK_NONE:
        update_facets(node_ids, quads, tri, facet_active, fe_x, fe_v, x, v, nrm, facet_n,
                      facet_area2)
        if check == CHECK_FORCE or list_is_stale(skin, pos, pos_ref, sphere_active,
                                                 sphere_active_ref, x, x_ref, facet_active,
                                                 facet_active_ref):
            return STATUS_REBUILD, 0
    n_act = _sphere_range(
        0, cand_sphere.shape[0], cand_sphere, seg_start, cand_facet, tri, facet_edge,
        facet_mat, facet_active, edge_valence, node_valence, x, v, nrm, facet_n, facet_area2,
        pos, vel, angvel, radius, material, sphere_active,
        young, ratio, tanf, beta, eta, with_rolling, dt, tol_dup,
        hist_s, hist_r, hist_on, kind, fid, cpt, cnr, delta, shp, weight,
        out_ff, out_fm, out_sphere_f, out_sphere_t)
    n_bad = scatter_nodes(cand_facet.shape[0], cand_facet, tri, quads, node_ids, x, shp,
                          weight, out_ff, out_fm, out_node_f)
    return (STATUS_NONFINITE if n_bad else STATUS_OK), n_act


@njit(cache=True, parallel=True)
def interface_pass_parallel(check, skin, node_ids, quads, tri, facet_edge, facet_mat,
                            facet_active, edge_valence, node_valence, fe_x, fe_v, x, v, nrm,
                            facet_n, facet_area2, x_ref, facet_active_ref, pos_ref,
                            sphere_active_ref, cand_sphere, seg_start, cand_facet,
                            pos, vel, angvel, radius, material, sphere_active,
                            young, ratio, tanf, beta, eta, with_rolling, dt, tol_dup,
                            hist_s, hist_r, hist_on, kind, fid, cpt, cnr, delta, shp, weight,
                            out_ff, out_fm, out_sphere_f, out_sphere_t, out_node_f):
    """:func:`interface_pass_serial` with the spheres shared among threads (same result)."""
    if check != CHECK_NONE:
        update_facets(node_ids, quads, tri, facet_active, fe_x, fe_v, x, v, nrm, facet_n,
                      facet_area2)
        if check == CHECK_FORCE or list_is_stale(skin, pos, pos_ref, sphere_active,
                                                 sphere_active_ref, x, x_ref, facet_active,
                                                 facet_active_ref):
            return STATUS_REBUILD, 0
    n_cs = cand_sphere.shape[0]
    n_act = 0
    for j in prange(N_CHUNKS):
        n_act += _sphere_range(
            j * n_cs // N_CHUNKS, (j + 1) * n_cs // N_CHUNKS, cand_sphere, seg_start,
            cand_facet, tri, facet_edge, facet_mat, facet_active, edge_valence, node_valence,
            x, v, nrm, facet_n, facet_area2, pos, vel, angvel, radius, material, sphere_active,
            young, ratio, tanf, beta, eta, with_rolling, dt, tol_dup,
            hist_s, hist_r, hist_on, kind, fid, cpt, cnr, delta, shp, weight,
            out_ff, out_fm, out_sphere_f, out_sphere_t)
    n_bad = scatter_nodes(cand_facet.shape[0], cand_facet, tri, quads, node_ids, x, shp,
                          weight, out_ff, out_fm, out_node_f)
    return (STATUS_NONFINITE if n_bad else STATUS_OK), n_act
