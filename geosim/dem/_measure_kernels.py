"""Numba kernels of the measurements: energies, unbalanced force, coordination, stress,
porosity. Each is its own pass over the arrays (never a flag in the force loop)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from geosim.dem.law import pair_parameters


@njit(cache=True)
def kinetic_energy(vel, angvel, mass, inertia, active):
    """``Σ ½ m |v|² + ½ I |ω|²`` over active spheres (J)."""
    e = 0.0
    for i in range(vel.shape[0]):
        if active[i]:
            e += 0.5 * mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
            e += 0.5 * inertia[i] * (angvel[i, 0] ** 2 + angvel[i, 1] ** 2 + angvel[i, 2] ** 2)
    return e


@njit(cache=True, inline="always")
def _pair_overlap(pos, radius, i, j):
    dx = pos[j, 0] - pos[i, 0]
    dy = pos[j, 1] - pos[i, 1]
    dz = pos[j, 2] - pos[i, 2]
    return radius[i] + radius[j] - math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, inline="always")
def _wall_overlap(pos, radius, i, wall_point, wall_normal, w):
    return radius[i] - ((pos[i, 0] - wall_point[w, 0]) * wall_normal[w, 0]
                        + (pos[i, 1] - wall_point[w, 1]) * wall_normal[w, 1]
                        + (pos[i, 2] - wall_point[w, 2]) * wall_normal[w, 2])


@njit(cache=True)
def contact_force_sum(pos, radius, material, young, ratio, tanf, beta, eta, pair_i, pair_j,
                      hist_s, wall_sphere, wall_id, n_wc, wall_point, wall_normal, wall_mat,
                      wall_hist_s):
    """``(Σ_c |f_c|, n_c)`` over contacts in overlap, ``|f_c| = √(F_n² + |f_s|²)``."""
    s = 0.0
    n_c = 0
    for p in range(pair_i.shape[0]):
        i = pair_i[p]
        j = pair_j[p]
        delta = _pair_overlap(pos, radius, i, j)
        if delta > 0.0:
            k_n = pair_parameters(radius[i], material[i], radius[j], material[j], young, ratio,
                                  tanf, beta, eta)[0]
            fn = k_n * delta
            s += math.sqrt(fn * fn + hist_s[p, 0] ** 2 + hist_s[p, 1] ** 2 + hist_s[p, 2] ** 2)
            n_c += 1
    for p in range(n_wc):
        i = wall_sphere[p]
        w = wall_id[p]
        delta = _wall_overlap(pos, radius, i, wall_point, wall_normal, w)
        if delta > 0.0:
            k_n = pair_parameters(radius[i], material[i], radius[i], wall_mat[w], young, ratio,
                                  tanf, beta, eta)[0]
            fn = k_n * delta
            s += math.sqrt(fn * fn + wall_hist_s[p, 0] ** 2 + wall_hist_s[p, 1] ** 2
                           + wall_hist_s[p, 2] ** 2)
            n_c += 1
    return s, n_c


@njit(cache=True)
def sphere_contact_force(pos, radius, material, active, young, ratio, tanf, beta, eta, pair_i,
                         pair_j, hist_s, out):
    """``out[i] = Σ_c |f_c|`` over the sphere–sphere contacts in overlap of each sphere (N),
    ``|f_c| = √(F_n² + |f_s|²)``; both spheres of a contact count it; inactive spheres 0."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    for p in range(pair_i.shape[0]):
        i = pair_i[p]
        j = pair_j[p]
        if not (active[i] and active[j]):
            continue
        delta = _pair_overlap(pos, radius, i, j)
        if delta > 0.0:
            k_n = pair_parameters(radius[i], material[i], radius[j], material[j], young, ratio,
                                  tanf, beta, eta)[0]
            fn = k_n * delta
            f = math.sqrt(fn * fn + hist_s[p, 0] ** 2 + hist_s[p, 1] ** 2 + hist_s[p, 2] ** 2)
            out[i] += f
            out[j] += f


@njit(cache=True)
def resultant_force_sum(force, mass, active, gx, gy, gz):
    """``(Σ_i |f_i + m_i g|, max_i |.|, n_active)`` from the force buffer before integration."""
    s = 0.0
    m = 0.0
    k = 0
    for i in range(force.shape[0]):
        if active[i]:
            fx = force[i, 0] + mass[i] * gx
            fy = force[i, 1] + mass[i] * gy
            fz = force[i, 2] + mass[i] * gz
            f = math.sqrt(fx * fx + fy * fy + fz * fz)
            s += f
            m = max(m, f)
            k += 1
    return s, m, k


@njit(cache=True)
def contact_counts(pos, radius, active, pair_i, pair_j, wall_sphere, wall_id, n_wc,
                   wall_point, wall_normal, with_walls, out_count):
    """Number of contacts in overlap of each sphere (``out_count`` int64 (n,))."""
    out_count[:] = 0
    for p in range(pair_i.shape[0]):
        i = pair_i[p]
        j = pair_j[p]
        if _pair_overlap(pos, radius, i, j) > 0.0:
            out_count[i] += 1
            out_count[j] += 1
    if with_walls:
        for p in range(n_wc):
            i = wall_sphere[p]
            if _wall_overlap(pos, radius, i, wall_point, wall_normal, wall_id[p]) > 0.0:
                out_count[i] += 1


@njit(cache=True)
def love_weber(pos, radius, material, young, ratio, tanf, beta, eta, pair_i, pair_j, hist_s,
               lo, hi, out_sigma):
    """Σ over contacts whose contact point lies in the box [lo, hi] of ``f_c ⊗ l_c``.

    ``l_c = x_j − x_i`` is the branch vector and ``f_c`` the force on *j*; the caller
    divides by the volume and flips the sign (tension positive).
    """
    out_sigma[:, :] = 0.0
    for p in range(pair_i.shape[0]):
        i = pair_i[p]
        j = pair_j[p]
        lx = pos[j, 0] - pos[i, 0]
        ly = pos[j, 1] - pos[i, 1]
        lz = pos[j, 2] - pos[i, 2]
        d = math.sqrt(lx * lx + ly * ly + lz * lz)
        delta = radius[i] + radius[j] - d
        if delta <= 0.0:
            continue
        a_i = radius[i] - 0.5 * delta
        c = (pos[i, 0] + a_i * lx / d, pos[i, 1] + a_i * ly / d, pos[i, 2] + a_i * lz / d)
        if not (lo[0] <= c[0] < hi[0] and lo[1] <= c[1] < hi[1] and lo[2] <= c[2] < hi[2]):
            continue
        k_n = pair_parameters(radius[i], material[i], radius[j], material[j], young, ratio,
                              tanf, beta, eta)[0]
        fn = k_n * delta
        # force on j: +fn n - fs
        f = (fn * lx / d - hist_s[p, 0], fn * ly / d - hist_s[p, 1],
             fn * lz / d - hist_s[p, 2])
        ll = (lx, ly, lz)
        for a in range(3):
            for b in range(3):
                out_sigma[a, b] += f[a] * ll[b]


@njit(cache=True)
def solid_volume_in_box(pos, radius, active, lo, hi, n_sub):
    """Volume of the spheres inside the box [lo, hi] (m³).

    Spheres wholly inside count exactly; spheres cut by the box are integrated by the
    midpoint rule on an ``n_sub³`` grid over their bounding cube.
    """
    v = 0.0
    for i in range(pos.shape[0]):
        if not active[i]:
            continue
        r = radius[i]
        inside = True
        outside = False
        for a in range(3):
            if pos[i, a] - r < lo[a] or pos[i, a] + r > hi[a]:
                inside = False
            if pos[i, a] + r <= lo[a] or pos[i, a] - r >= hi[a]:
                outside = True
        if outside:
            continue
        if inside:
            v += 4.0 / 3.0 * np.pi * r ** 3
            continue
        h = 2.0 * r / n_sub
        k = 0
        for ax in range(n_sub):
            x = pos[i, 0] - r + (ax + 0.5) * h
            if x < lo[0] or x >= hi[0]:
                continue
            for ay in range(n_sub):
                y = pos[i, 1] - r + (ay + 0.5) * h
                if y < lo[1] or y >= hi[1]:
                    continue
                for az in range(n_sub):
                    z = pos[i, 2] - r + (az + 0.5) * h
                    if z < lo[2] or z >= hi[2]:
                        continue
                    if ((x - pos[i, 0]) ** 2 + (y - pos[i, 1]) ** 2
                            + (z - pos[i, 2]) ** 2) < r * r:
                        k += 1
        # scale so the grid reproduces the exact volume of the whole sphere
        k_all = 0
        for ax in range(n_sub):
            for ay in range(n_sub):
                for az in range(n_sub):
                    if (((ax + 0.5) * h - r) ** 2 + ((ay + 0.5) * h - r) ** 2
                            + ((az + 0.5) * h - r) ** 2) < r * r:
                        k_all += 1
        v += 4.0 / 3.0 * np.pi * r ** 3 * k / k_all
    return v


@njit(cache=True)
def elastic_energy(pos, radius, material, young, ratio, tanf, beta, eta, pair_i, pair_j,
                   hist_s, hist_r, with_rolling, wall_sphere, wall_id, n_wc, wall_point,
                   wall_normal, wall_mat, wall_hist_s, wall_hist_r):
    """Stored spring energy ``Σ ½K_nδ² + |f_s|²/(2K_s) + |m_r|²/(2k_r)`` (J), over the
    sphere pairs and the wall contacts."""
    e = 0.0
    for p in range(pair_i.shape[0]):
        i = pair_i[p]
        j = pair_j[p]
        delta = _pair_overlap(pos, radius, i, j)
        if delta > 0.0:
            k_n, k_s, _t, k_r, _e = pair_parameters(radius[i], material[i], radius[j],
                                                    material[j], young, ratio, tanf, beta, eta)
            e += 0.5 * k_n * delta * delta
            e += 0.5 * (hist_s[p, 0] ** 2 + hist_s[p, 1] ** 2 + hist_s[p, 2] ** 2) / k_s
            if with_rolling and k_r > 0.0:
                e += 0.5 * (hist_r[p, 0] ** 2 + hist_r[p, 1] ** 2 + hist_r[p, 2] ** 2) / k_r
    for p in range(n_wc):
        i = wall_sphere[p]
        w = wall_id[p]
        delta = _wall_overlap(pos, radius, i, wall_point, wall_normal, w)
        if delta > 0.0:
            k_n, k_s, _t, k_r, _e = pair_parameters(radius[i], material[i], radius[i],
                                                    wall_mat[w], young, ratio, tanf, beta, eta)
            e += 0.5 * k_n * delta * delta
            e += 0.5 * (wall_hist_s[p, 0] ** 2 + wall_hist_s[p, 1] ** 2
                        + wall_hist_s[p, 2] ** 2) / k_s
            if with_rolling and k_r > 0.0:
                e += 0.5 * (wall_hist_r[p, 0] ** 2 + wall_hist_r[p, 1] ** 2
                            + wall_hist_r[p, 2] ** 2) / k_r
    return e
