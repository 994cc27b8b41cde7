"""Seam spheres: fill the holes of the sample's wall layers with spheres centred on its faces.

A flipped seam is a mirror plane, and the sample was compacted between rigid walls, so no
sphere centre lies within a radius of it: two loose wall layers meet at every seam (over
slabs two mean diameters thick, +0.015 … +0.034 above the bulk porosity without this
step). The wall layers have holes. A sphere whose centre lies *on* a face plane is its own
mirror image across that plane, so it can sit in such a hole, half in the sample and half
in its image, without overlapping anything; likewise a sphere centred on an edge line of
the cube (two planes) or on a corner (three).

:func:`seam_spheres` finds them greedily: clearances (distance to the nearest sphere
surface, sample spheres and all their mirror images counted) on a grid of points on the
six faces, the twelve edges and the eight corners; the point of largest clearance is moved
to the local maximum of the clearance within its plane, line or corner (Nelder–Mead), a
sphere of that radius (at most the class's largest) is added if it is at least the class's
smallest radius, the clearances around it and its images are lowered, and so on until no
hole admits a sphere of the class. The spheres touch their neighbours to :data:`GAP` of
their radius, without contact or force: they fill the space of the seam without changing
the stresses of the sample (rattlers until the zone is loaded).

Where a seam sphere would lie on a zone face or a class boundary aligned on a block face,
it straddles that plane and is trimmed away with the other straddling spheres, so those
faces keep the sample's wall layer exactly as without the fill.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.optimize import minimize
from scipy.spatial import cKDTree

#: Grid spacing of the candidate centres, in mean radii.
SPACING = 0.1
#: A seam sphere stops this fraction of its radius short of touching the spheres that bound
#: its hole, so that it is definitely not in contact (a touch at zero overlap would count
#: as a contact or not by rounding): it carries no force and leaves the sample's stresses
#: as they were.
GAP = 1e-9
#: Nearest centres asked of the tree for a clearance bound.
_K = 12


def mirror_images(position: np.ndarray, edge: float) -> np.ndarray:
    """The 27 mirror cells around ``[0, L]³``: float64 (27, n, 3).

    Cell ``(i, j, k)`` ∈ {−1, 0, 1}³ maps each coordinate by ``x ↦ −x`` (−1), ``x`` (0) or
    ``2L − x`` (1): the sample's neighbourhood in any tiling of flipped blocks.
    """
    p = np.asarray(position, float).reshape(-1, 3)
    out = np.empty((27,) + p.shape)
    for c, idx in enumerate(itertools.product((-1, 0, 1), repeat=3)):
        for d, k in enumerate(idx):
            out[c, :, d] = -p[:, d] if k == -1 else (2 * edge - p[:, d] if k == 1
                                                      else p[:, d])
    return out


def _candidates(edge: float, h: float):
    """Candidate centres on the faces, edges and corners of the cube, and for each the
    mask of its free axes (the others are pinned on a face plane, 0 or L)."""
    g = np.arange(0.5 * h, edge, h)
    pts, free = [], []
    for ax in range(3):  # faces: one pinned axis
        o = [d for d in range(3) if d != ax]
        u, v = np.meshgrid(g, g, indexing="ij")
        for side in (0.0, edge):
            c = np.empty((u.size, 3))
            c[:, ax], c[:, o[0]], c[:, o[1]] = side, u.ravel(), v.ravel()
            pts.append(c)
            free.append(np.broadcast_to(np.arange(3) != ax, c.shape))
    for ax in range(3):  # edges: one free axis
        o = [d for d in range(3) if d != ax]
        for s1, s2 in itertools.product((0.0, edge), repeat=2):
            c = np.empty((g.size, 3))
            c[:, ax], c[:, o[0]], c[:, o[1]] = g, s1, s2
            pts.append(c)
            free.append(np.broadcast_to(np.arange(3) == ax, c.shape))
    pts.append(np.array(list(itertools.product((0.0, edge), repeat=3))))  # corners
    free.append(np.zeros((8, 3), bool))
    return np.concatenate(pts), np.concatenate(free)


def _plane_limit(p: np.ndarray, free: np.ndarray, edge: float) -> np.ndarray:
    """Distance to the nearest face plane the centre is not pinned on (a sphere may not
    cross a plane it is not centred on: it would overlap its own image)."""
    d = np.where(free, np.minimum(p, edge - p), np.inf)
    return d.min(axis=-1)


def seam_spheres(position: np.ndarray, radius: np.ndarray, edge: float, r_min: float,
                 r_max: float, spacing: float | None = None):
    """Spheres centred on the faces, edges and corners of a walled sample, in its holes.

    Parameters
    ----------
    position : float64 (n, 3), m, inside ``[0, L]³``
    radius : float64 (n,), m
    edge : float, m
        Sample edge L.
    r_min, r_max : float, m
        Radius range of the class; a hole is filled if it admits ``r_min``, with a sphere
        of its size, at most ``r_max``.
    spacing : float, m, optional
        Grid spacing of the candidate centres; default :data:`SPACING` mean radii.

    Returns
    -------
    position : float64 (m, 3)
        Each centre has one, two or three coordinates exactly 0 or ``edge``.
    radius : float64 (m,)
        In ``[r_min, r_max]``; every sphere stops :data:`GAP` of its radius short of the
        spheres (or images) that bound its hole.
    """
    L = float(edge)
    h = spacing if spacing is not None else SPACING * 0.5 * (r_min + r_max)
    env = mirror_images(position, L).reshape(-1, 3)
    env_r = np.tile(np.asarray(radius, float), 27)
    near = np.all((env > -2 * r_max - h) & (env < L + 2 * r_max + h), axis=1)
    env, env_r = env[near], env_r[near]
    tree = cKDTree(env)
    k = min(_K, env.shape[0])

    cand, free = _candidates(L, h)
    # over the nearest centres only: an upper bound of the clearance, which only decides
    # where to look; every sphere added is checked exactly (clearance below)
    d, j = tree.query(cand, k=k)
    clear = np.minimum((d - env_r[j]).min(axis=1), _plane_limit(cand, free, L))
    ctree = cKDTree(cand)
    new_p = np.empty((0, 3))
    new_r = np.empty(0)
    out_p, out_r = [], []

    def clearance(p: np.ndarray, fr: np.ndarray) -> float:
        """Exact: a surface nearer than the bound c of the nearest centres has its centre
        within c + r_max."""
        dd, jj = tree.query(p, k=k)
        c = float((dd - env_r[jj]).min())
        jj = np.asarray(tree.query_ball_point(p, c + r_max), dtype=np.intp)
        if jj.size:
            c = min(c, float((np.linalg.norm(env[jj] - p, axis=1) - env_r[jj]).min()))
        c = min(c, float(_plane_limit(p, fr, L)))
        if new_r.size:
            c = min(c, float((np.linalg.norm(new_p - p, axis=1) - new_r).min()))
        return c

    while True:
        i = int(np.argmax(clear))
        if clear[i] < r_min:
            break
        p0, fr = cand[i].copy(), free[i]
        best = clearance(p0, fr)
        if fr.any():
            # the spheres that can bound a hole near p0 (the search moves by about h)
            reach = best + r_max + 4.0 * h
            loc = np.asarray(tree.query_ball_point(p0, reach), dtype=np.intp)
            lp, lr = env[loc], env_r[loc]
            if new_r.size:
                m = np.linalg.norm(new_p - p0, axis=1) < reach
                lp, lr = np.concatenate([lp, new_p[m]]), np.concatenate([lr, new_r[m]])

            def neg(x, p0=p0, fr=fr, lp=lp, lr=lr):
                q = p0.copy()
                q[fr] = x
                c = np.sqrt(((lp - q) ** 2).sum(axis=1)) - lr
                return -min(c.min(initial=np.inf), float(_plane_limit(q, fr, L)))

            res = minimize(neg, p0[fr], method="Nelder-Mead",
                           options=dict(xatol=1e-7 * L, fatol=1e-9 * L,
                                        initial_simplex=p0[fr] + np.vstack(
                                            [np.zeros(fr.sum()), 0.5 * h * np.eye(fr.sum())])))
            q = p0.copy()
            q[fr] = res.x
            cq = clearance(q, fr)  # the full check: the search may have left the set
            if cq > best:
                best, p0 = cq, q
        clear[i] = -np.inf
        if best < r_min:
            continue
        r = min(best * (1.0 - GAP), r_max)
        out_p.append(p0)
        out_r.append(r)
        im = mirror_images(p0, L).reshape(-1, 3)
        new_p = np.concatenate([new_p, im])
        new_r = np.concatenate([new_r, np.full(im.shape[0], r)])
        for q, idx in zip(im, ctree.query_ball_point(im, r + r_max + h), strict=True):
            if idx:
                idx = np.asarray(idx)
                clear[idx] = np.minimum(clear[idx], np.linalg.norm(cand[idx] - q, axis=1) - r)
    return np.array(out_p).reshape(-1, 3), np.array(out_r)


def fraction_inside(position: np.ndarray, edge: float) -> np.ndarray:
    """Share of each seam sphere inside the cube: 1/2 on a face, 1/4 on an edge, 1/8 on a
    corner (1 for an ordinary sphere), float64 (n,)."""
    on = (position == 0.0) | (position == edge)
    return 0.5 ** on.sum(axis=1)
