"""Verlet neighbour lists on a cell grid, with spatial sorting and contact history.

The list holds every sphere pair closer than ``r_i + r_j + skin`` and every sphere–wall pair
closer than ``r + skin``. It is rebuilt only when a sphere has moved more than half the
skin (or a wall plus a sphere together more than the skin) since the last build; shear
forces and rolling moments of pairs that persist are carried over.

For two threads without write races, spheres are split into ``n_chunks`` index ranges that
are wider than the index distance of almost every pair (the grid orders spheres along the
longest axis of the packing); the force loop then runs the chunks in three colours
(``c mod 3``), so two chunks running at once never touch the same sphere. The few pairs
that span more than one chunk (``leftover``) are done serially. The result does not depend
on the number of threads.
"""

from __future__ import annotations

import numpy as np

from geosim.dem import _neigh_kernels as K
from geosim.dem.state import DEState
from geosim.dem.walls import Walls
from geosim.errors import ConfigError

#: Number of blocks for reproducible reductions over spheres.
N_BLOCKS = 64


class NeighbourList:
    """Candidate pairs, their contact history and the chunking of the force loop.

    Parameters
    ----------
    skin : float, m
        Verlet skin; candidates are pairs within ``r_i + r_j + skin``.
    with_rolling : bool
        Keep a rolling-moment history (eqs. 8–12).
    sort_every : int
        Spatially reorder the spheres every this many rebuilds (0: never). Reordering
        permutes all :class:`DEState` arrays; ``state.ids`` keeps the original index and
        :attr:`last_perm` the permutation of the last reorder (``new[k] = old[perm[k]]``);
        :attr:`n_sorts` counts reorders, so a holder of per-sphere data (the interface's
        sphere–facet history) can tell when to remap.

    Attributes
    ----------
    pair_i, pair_j : int32 (n_pairs,)
        Owner and partner; ``pair_i`` is non-decreasing, partners sorted within a segment.
    seg_start : int64 (n + 1,)
    hist_s, hist_r : float64 (n_pairs, 3)
        Shear force and rolling moment on the owner.
    wall_sphere, wall_id : int32 (n_wc,), sorted by sphere
    wall_hist_s, wall_hist_r : float64 (n_wc, 3)
    n_chunks : int; leftover : int64 (n_left,)
    chunk_sphere_start, chunk_wall_start : int64 (n_chunks + 1,)
        Spheres ``[chunk_sphere_start[c], chunk_sphere_start[c+1])`` form chunk c; their
        wall contacts are ``[chunk_wall_start[c], chunk_wall_start[c+1])``.
    late : bool (n,); late_idx : int64 (n_late,); late_wall_lo, late_wall_hi : int64 (n_late,)
        Spheres of leftover pairs (the fused loop integrates them after those pairs), and
        the wall contacts ``[late_wall_lo[q], late_wall_hi[q])`` of each.
    wall_fc : float64 (n_wc, 3); chunk_disp : float64 (n_chunks + 1,);
    chunk_bad : int64 (n_chunks + 1,)
        Scratch of the force loops: each wall contact's force on its sphere; each chunk's
        (and the late spheres') largest displacement² since the build and non-finite flag.
    n_builds : int
    """

    def __init__(self, skin: float, with_rolling: bool = False, sort_every: int = 10):
        if not skin > 0:
            raise ConfigError("must be > 0", "dem.skin", skin)
        self.skin = float(skin)
        self.with_rolling = bool(with_rolling)
        self.sort_every = int(sort_every)
        self.n_builds = 0
        self.n_pairs = 0
        self.n_wc = 0
        self.pair_i = np.zeros(0, np.int32)
        self.pair_j = np.zeros(0, np.int32)
        self.seg_start = np.zeros(1, np.int64)
        self.hist_s = np.zeros((0, 3))
        self.hist_r = np.zeros((1, 3))
        self.wall_sphere = np.zeros(0, np.int32)
        self.wall_id = np.zeros(0, np.int32)
        self.wall_hist_s = np.zeros((0, 3))
        self.wall_hist_r = np.zeros((1, 3))
        self._no_chunks(0)
        self.pos_ref = np.zeros((0, 3))
        self.wall_ref = np.zeros((0, 3))
        self.last_perm: np.ndarray | None = None
        self.n_sorts = 0  # bumps whenever the spheres were reordered (remap external data)
        self._block = np.zeros(N_BLOCKS)
        self._pairs_per_sphere = 8.0  # first guess for the search buffers
        self._dirty = True

    # ------------------------------------------------------------------ criteria
    def invalidate(self) -> None:
        """Force a rebuild at the next :meth:`update` (after activating/removing spheres)."""
        self._dirty = True

    def needs_rebuild(self, state: DEState, walls: Walls | None = None) -> bool:
        """True if a sphere moved more than skin/2, or a sphere and a wall more than skin."""
        if self._dirty or self.pos_ref.shape != state.pos.shape:
            return True
        d2 = K.max_displacement_sq_serial(state.pos, self.pos_ref, state.active, N_BLOCKS,
                                   self._block)
        if not np.isfinite(d2):
            return True
        d = np.sqrt(d2)
        w = 0.0
        if walls is not None and walls.n:
            w = float(np.max(np.linalg.norm(walls.point - self.wall_ref, axis=1)))
        return 2.0 * d > self.skin or d + w > self.skin

    def update(self, state: DEState, walls: Walls | None = None) -> bool:
        """Rebuild if :meth:`needs_rebuild`; return True when it did."""
        if self.needs_rebuild(state, walls):
            self.build(state, walls)
            return True
        return False

    # ------------------------------------------------------------------ build
    def _grid(self, state: DEState):
        act = state.active
        p = state.pos[act]
        r = state.radius[act]
        lo = p.min(axis=0) - 1e-9
        hi = p.max(axis=0) + 1e-9
        ext = hi - lo
        h = 2.0 * float(np.median(r)) + self.skin
        n_act = p.shape[0]
        # keep the grid at most ~4 cells per sphere (sparse clouds, deposition)
        while np.prod(np.floor(ext / h) + 1) > 4 * n_act + 64:
            h *= 1.26
        dims = (np.floor(ext / h) + 1).astype(np.int64)
        axes = np.argsort(-ext, kind="stable").astype(np.int64)  # longest axis slowest
        return lo, h, dims, axes

    def build(self, state: DEState, walls: Walls | None = None) -> None:
        """Rebuild pairs and wall candidates, optionally reorder spheres spatially."""
        n = state.n
        if state.n_active == 0:
            self._set_empty(state, walls)
            return
        lo, h, dims, axes = self._grid(state)
        n_cells = int(np.prod(dims))
        cell = np.empty(n, np.int64)
        cell_start = np.empty(n_cells + 2, np.int64)
        order = np.empty(n, np.int64)
        K.bin_spheres(state.pos, state.active, lo, 1.0 / h, dims, axes, cell, cell_start,
                      order)
        perm = np.arange(n, dtype=np.int64)
        reorder = self.sort_every > 0 and self.n_builds % self.sort_every == 0
        if reorder and not np.array_equal(order, perm):
            perm = order.copy()
            state.permute(perm)
            self.last_perm = perm
            self.n_sorts += 1
            K.bin_spheres(state.pos, state.active, lo, 1.0 / h, dims, axes, cell,
                          cell_start, order)
        seg_start, pair_i, pair_j = self._search(state, lo, 1.0 / h, dims, axes, cell_start,
                                                 order)
        n_pairs = int(seg_start[-1])
        hist_s = np.zeros((n_pairs, 3))
        hist_r = np.zeros((n_pairs if self.with_rolling else 1, 3))
        if self.n_pairs and self.seg_start.shape[0] == n + 1:
            K.transfer_history(seg_start, pair_j, perm, self.seg_start, self.pair_j,
                               self.hist_s, self.hist_r, hist_s, hist_r, self.with_rolling)
        self._build_walls(state, walls, perm)
        self.pair_i, self.pair_j, self.seg_start = pair_i, pair_j, seg_start
        self.hist_s, self.hist_r, self.n_pairs = hist_s, hist_r, n_pairs
        self._chunk(n)
        self._fused_layout(n)
        self.pos_ref = state.pos.copy()
        self.wall_ref = walls.point.copy() if walls is not None else np.zeros((0, 3))
        self.n_builds += 1
        self._dirty = False

    def _search(self, state: DEState, lo, inv_h, dims, axes, cell_start, order):
        """Candidate pairs by one cell search into per-block buffers sized from the last
        build (a second search only when a block overflows, or at the first build):
        ``seg_start``, ``pair_i``, ``pair_j``."""
        n = state.n
        n_sb = max(1, min(256, n // 128))
        bounds = (np.arange(n_sb + 1, dtype=np.int64) * n) // n_sb
        cap = np.ceil(1.25 * self._pairs_per_sphere * np.diff(bounds)).astype(np.int64) + 32
        count = np.empty(n, np.int64)
        used = np.empty(n_sb, np.int64)
        for _ in range(2):
            buf_start = np.zeros(n_sb + 1, np.int64)
            np.cumsum(cap, out=buf_start[1:])
            buf = np.empty(int(buf_start[-1]), np.int32)
            K.search_pairs(state.pos, state.radius, state.active, lo, inv_h, dims, axes,
                           cell_start, order, self.skin, n_sb, buf_start, count, buf, used)
            if np.all(used <= cap):
                break
            cap = used.copy()
        seg_start = np.zeros(n + 1, np.int64)
        np.cumsum(count, out=seg_start[1:])
        n_pairs = int(seg_start[-1])
        pair_i = np.empty(n_pairs, np.int32)
        pair_j = np.empty(n_pairs, np.int32)
        K.compact_pairs(n_sb, buf_start, buf, seg_start, pair_i, pair_j)
        self._pairs_per_sphere = max(1.0, n_pairs / max(1, state.n_active))
        return seg_start, pair_i, pair_j

    def _build_walls(self, state: DEState, walls: Walls | None, perm: np.ndarray) -> None:
        if walls is None or walls.n == 0:
            self.n_wc = 0
            self.wall_sphere = np.zeros(0, np.int32)
            self.wall_id = np.zeros(0, np.int32)
            self.wall_fc = np.zeros((0, 3))
            return
        cap = max(16, self.wall_sphere.shape[0])
        while True:
            ws = np.empty(cap, np.int32)
            wi = np.empty(cap, np.int32)
            k = K.wall_candidates(state.pos, state.radius, state.active, walls.point,
                                  walls.normal, self.skin, ws, wi)
            if k <= cap:
                break
            cap = int(1.5 * k) + 16
        hs = np.zeros((k, 3))
        hr = np.zeros((k if self.with_rolling else 1, 3))
        if self.n_wc:
            K.transfer_wall_history(ws, wi, k, perm, self.wall_sphere, self.wall_id,
                                    self.n_wc, self.wall_hist_s, self.wall_hist_r, hs, hr,
                                    self.with_rolling)
        self.wall_sphere, self.wall_id = ws[:k].copy(), wi[:k].copy()
        self.wall_hist_s, self.wall_hist_r, self.n_wc = hs, hr, k
        self.wall_fc = np.zeros((k, 3))

    def _chunk(self, n: int) -> None:
        if self.n_pairs == 0:
            self.n_chunks = 1
            self.leftover = np.zeros(0, np.int64)
            self.chunk_pair_start = np.zeros(2, np.int64)
            return
        span = np.abs(self.pair_j.astype(np.int64) - self.pair_i)
        width = int(np.quantile(span, 0.999)) + 1
        n_ch = max(1, n // width)
        if n_ch >= 6:
            n_ch -= n_ch % 6  # balanced over 3 colours x 2 threads
        self.n_chunks = n_ch
        ci = ((self.pair_i.astype(np.int64) + 1) * n_ch - 1) // n
        cj = ((self.pair_j.astype(np.int64) + 1) * n_ch - 1) // n
        self.leftover = np.flatnonzero(np.abs(ci - cj) > 1).astype(np.int64)
        starts = (np.arange(n_ch + 1, dtype=np.int64) * n) // n_ch
        self.chunk_pair_start = self.seg_start[starts].copy()

    def _fused_layout(self, n: int) -> None:
        """Sphere and wall-contact range of each chunk, and the spheres of leftover pairs,
        for the fused loop (``_loop_kernels``)."""
        n_ch = self.n_chunks
        self.chunk_sphere_start = (np.arange(n_ch + 1, dtype=np.int64) * n) // n_ch
        ws = self.wall_sphere[: self.n_wc]
        self.chunk_wall_start = np.searchsorted(ws, self.chunk_sphere_start).astype(np.int64)
        self.late = np.zeros(n, np.bool_)
        self.late[self.pair_i[self.leftover]] = True
        self.late[self.pair_j[self.leftover]] = True
        self.late_idx = np.flatnonzero(self.late).astype(np.int64)
        self.late_wall_lo = np.searchsorted(ws, self.late_idx, "left").astype(np.int64)
        self.late_wall_hi = np.searchsorted(ws, self.late_idx, "right").astype(np.int64)
        self.chunk_disp = np.zeros(n_ch + 1)
        self.chunk_bad = np.zeros(n_ch + 1, np.int64)

    def _no_chunks(self, n: int) -> None:
        self.n_chunks = 1
        self.leftover = np.zeros(0, np.int64)
        self.chunk_pair_start = np.zeros(2, np.int64)
        self.chunk_sphere_start = np.array([0, n], np.int64)
        self.chunk_wall_start = np.zeros(2, np.int64)
        self.late = np.zeros(n, np.bool_)
        self.late_idx = np.zeros(0, np.int64)
        self.late_wall_lo = np.zeros(0, np.int64)
        self.late_wall_hi = np.zeros(0, np.int64)
        self.wall_fc = np.zeros((0, 3))
        self.chunk_disp = np.zeros(2)
        self.chunk_bad = np.zeros(2, np.int64)

    def _set_empty(self, state: DEState, walls: Walls | None) -> None:
        n = state.n
        self.pair_i = np.zeros(0, np.int32)
        self.pair_j = np.zeros(0, np.int32)
        self.seg_start = np.zeros(n + 1, np.int64)
        self.hist_s = np.zeros((0, 3))
        self.hist_r = np.zeros((1, 3))
        self.n_pairs = 0
        self.n_wc = 0
        self.wall_sphere = np.zeros(0, np.int32)
        self.wall_id = np.zeros(0, np.int32)
        self._no_chunks(n)
        self.pos_ref = state.pos.copy()
        self.wall_ref = walls.point.copy() if walls is not None else np.zeros((0, 3))
        self.n_builds += 1
        self._dirty = False
