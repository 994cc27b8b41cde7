"""Numba kernels that evaluate the contact law over pair lists and add into force buffers."""

from __future__ import annotations

import math

from numba import njit, prange

from geosim.dem.law import (
    linear_contact_values,
    pair_parameters,
    rolling_half_increment,
    shear_half_increment,
)


@njit(cache=True)
def _pair_range(p0, p1, pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta,
                pair_i, pair_j, hist_s, hist_r, with_rolling, trapezoid, dt, out_force,
                out_torque):
    """Geometry (eq. 5), law (eqs. 4–12) and scatter (eq. 13) of pairs ``p0 ≤ p < p1``.

    The loop body is written out here, not called: Numba compiled the same body as an
    inlined helper about four times slower.
    """
    for p in range(p0, p1):
        i = pair_i[p]
        j = pair_j[p]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        dz = pos[j, 2] - pos[i, 2]
        r_i = radius[i]
        r_j = radius[j]
        d2 = dx * dx + dy * dy + dz * dz
        rs = r_i + r_j
        if d2 >= rs * rs or d2 == 0.0:
            hist_s[p, 0] = 0.0
            hist_s[p, 1] = 0.0
            hist_s[p, 2] = 0.0
            if with_rolling:
                hist_r[p, 0] = 0.0
                hist_r[p, 1] = 0.0
                hist_r[p, 2] = 0.0
            continue
        d = math.sqrt(d2)
        inv = 1.0 / d
        nx = dx * inv
        ny = dy * inv
        nz = dz * inv
        delta = rs - d
        a_i = r_i - 0.5 * delta
        a_j = r_j - 0.5 * delta
        dvx = vel[j, 0] - vel[i, 0]
        dvy = vel[j, 1] - vel[i, 1]
        dvz = vel[j, 2] - vel[i, 2]
        wix = angvel[i, 0]
        wiy = angvel[i, 1]
        wiz = angvel[i, 2]
        wjx = angvel[j, 0]
        wjy = angvel[j, 1]
        wjz = angvel[j, 2]
        k_n, k_s, tan_phi, k_r, eta_r = pair_parameters(r_i, material[i], r_j, material[j],
                                                        young, ratio, tanf, beta, eta)
        pr = p if with_rolling else 0
        hsx = hist_s[p, 0]
        hsy = hist_s[p, 1]
        hsz = hist_s[p, 2]
        hrx = hist_r[pr, 0]
        hry = hist_r[pr, 1]
        hrz = hist_r[pr, 2]
        share = 1.0
        if trapezoid:
            # the geometry of the step before (positions x - v dt), to first order in the
            # displacement: normal n - dt P_n dv / d, overlap δ + dt dv·n
            dvn = dvx * nx + dvy * ny + dvz * nz
            c = dt * inv
            ox = nx - c * (dvx - dvn * nx)
            oy = ny - c * (dvy - dvn * ny)
            oz = nz - c * (dvz - dvn * nz)
            b_i = a_i - 0.5 * dt * dvn
            b_j = a_j - 0.5 * dt * dvn
            hsx, hsy, hsz = shear_half_increment(ox, oy, oz, b_i, b_j, dvx, dvy, dvz, wix,
                                                 wiy, wiz, wjx, wjy, wjz, k_s, dt, hsx, hsy,
                                                 hsz)
            if with_rolling and k_r > 0.0:
                hrx, hry, hrz = rolling_half_increment(ox, oy, oz, wix, wiy, wiz, wjx, wjy,
                                                       wjz, k_r, dt, hrx, hry, hrz)
            share = 0.5
        fn, fsx, fsy, fsz, mrx, mry, mrz = linear_contact_values(
            nx, ny, nz, delta, a_i, a_j, dvx, dvy, dvz, wix, wiy, wiz, wjx, wjy, wjz,
            k_n, k_s, tan_phi, k_r, eta_r, dt, hsx, hsy, hsz, hrx, hry, hrz, with_rolling,
            share)
        hist_s[p, 0] = fsx
        hist_s[p, 1] = fsy
        hist_s[p, 2] = fsz
        if with_rolling and k_r > 0.0:
            hist_r[p, 0] = mrx
            hist_r[p, 1] = mry
            hist_r[p, 2] = mrz
        fx = fsx - fn * nx
        fy = fsy - fn * ny
        fz = fsz - fn * nz
        out_force[i, 0] += fx
        out_force[i, 1] += fy
        out_force[i, 2] += fz
        out_force[j, 0] -= fx
        out_force[j, 1] -= fy
        out_force[j, 2] -= fz
        # n x fs, shared by both torques (eq. 13)
        cx = ny * fsz - nz * fsy
        cy = nz * fsx - nx * fsz
        cz = nx * fsy - ny * fsx
        out_torque[i, 0] += a_i * cx + mrx
        out_torque[i, 1] += a_i * cy + mry
        out_torque[i, 2] += a_i * cz + mrz
        out_torque[j, 0] += a_j * cx - mrx
        out_torque[j, 1] += a_j * cy - mry
        out_torque[j, 2] += a_j * cz - mrz


@njit(cache=True, inline="always")
def leftover_pairs(pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta, pair_i,
                   pair_j, chunk_pair_start, hist_s, hist_r, with_rolling, trapezoid, dt, out_force,
                   out_torque):
    """The leftover pairs ``[chunk_pair_start[0], chunk_pair_start[1])``, serially."""
    _pair_range(chunk_pair_start[0], chunk_pair_start[1], pos, vel, angvel, radius, material,
                young, ratio, tanf, beta, eta, pair_i, pair_j, hist_s, hist_r, with_rolling, trapezoid,
                dt, out_force, out_torque)


@njit(cache=True, inline="always")
def chunk_pairs(k, pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta, pair_i,
                pair_j, chunk_pair_start, hist_s, hist_r, with_rolling, trapezoid, dt, out_force,
                out_torque):
    """The pairs of chunk k, ``[chunk_pair_start[k+1], chunk_pair_start[k+2])``: they touch
    only spheres of chunks k and k+1."""
    _pair_range(chunk_pair_start[k + 1], chunk_pair_start[k + 2], pos, vel, angvel, radius,
                material, young, ratio, tanf, beta, eta, pair_i, pair_j, hist_s, hist_r,
                with_rolling, trapezoid, dt, out_force, out_torque)


@njit(cache=True, parallel=True)
def sphere_forces_parallel(pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta,
                           pair_i, pair_j, chunk_pair_start, n_chunks, hist_s, hist_r,
                           with_rolling, trapezoid, dt, out_force, out_torque):
    """Add all sphere–sphere contact forces and torques into ``out_force``/``out_torque``.

    Parameters
    ----------
    pos, vel, angvel : float64 (n, 3)
    radius : float64 (n,); material : int32 (n,)
    young, ratio, tanf, beta, eta : float64 (n_mat,)
        Modulus (Pa), α, tan φ, β, η.
    pair_i, pair_j : int32 (n_pairs,)
        In force-loop order (:func:`geosim.dem._neigh_kernels.processing_order`).
    chunk_pair_start : int64 (n_chunks + 2,)
        Leftover pairs ``[0, chunk_pair_start[1])``; chunk k's pairs
        ``[chunk_pair_start[k+1], chunk_pair_start[k+2])``, which touch only spheres of
        chunks k and k+1.
    hist_s, hist_r : float64 (n_pairs, 3)
        Contact history, updated in place.
    with_rolling : bool
    trapezoid : bool
        Shear and rolling increments by the trapezoidal rule (``geosim.dem.law``).
    dt : float, s
    out_force, out_torque : float64 (n, 3)
        Accumulators (N, N·m).

    Notes
    -----
    The leftover pairs first, serially; then the even chunks in parallel, then the odd
    ones: two chunks running at once never touch the same sphere, and the serial twin
    :func:`sphere_forces_serial` visits the chunks in the same order, so the sums do not
    depend on the number of threads.
    """
    leftover_pairs(pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta, pair_i,
                   pair_j, chunk_pair_start, hist_s, hist_r, with_rolling, trapezoid, dt, out_force,
                   out_torque)
    for colour in range(2):
        for t in prange((n_chunks - colour + 1) // 2):
            chunk_pairs(colour + 2 * t, pos, vel, angvel, radius, material, young, ratio,
                        tanf, beta, eta, pair_i, pair_j, chunk_pair_start, hist_s, hist_r,
                        with_rolling, trapezoid, dt, out_force, out_torque)


@njit(cache=True)
def sphere_forces_serial(pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta,
                         pair_i, pair_j, chunk_pair_start, n_chunks, hist_s, hist_r,
                         with_rolling, trapezoid, dt, out_force, out_torque):
    """Single-thread twin of :func:`sphere_forces_parallel` (same order, same sums)."""
    leftover_pairs(pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta, pair_i,
                   pair_j, chunk_pair_start, hist_s, hist_r, with_rolling, trapezoid, dt, out_force,
                   out_torque)
    for colour in range(2):
        for t in range((n_chunks - colour + 1) // 2):
            chunk_pairs(colour + 2 * t, pos, vel, angvel, radius, material, young, ratio,
                        tanf, beta, eta, pair_i, pair_j, chunk_pair_start, hist_s, hist_r,
                        with_rolling, trapezoid, dt, out_force, out_torque)


@njit(cache=True)
def wall_range(p0, p1, pos, vel, angvel, radius, material, young, ratio, tanf,
               beta, eta, wall_point, wall_normal, wall_vel, wall_mat, wall_sphere, wall_id,
               hist_s, hist_r, with_rolling, trapezoid, dt, out_force, out_torque, out_fc):
    """Sphere–plane contacts ``p0 ≤ p < p1``; the plane acts as a sphere of the same radius.

    The normal from the sphere (*i*) to the wall (*j*) is ``-wall_normal``; the overlap is
    ``δ = r − (x − p)·n_w``. Adds into the sphere's ``out_force``/``out_torque`` and writes
    the force on the sphere to ``out_fc[p]`` (float64 (n_wc, 3); zero out of contact).
    """
    for p in range(p0, p1):
        i = wall_sphere[p]
        w = wall_id[p]
        r = radius[i]
        dist = ((pos[i, 0] - wall_point[w, 0]) * wall_normal[w, 0]
                + (pos[i, 1] - wall_point[w, 1]) * wall_normal[w, 1]
                + (pos[i, 2] - wall_point[w, 2]) * wall_normal[w, 2])
        delta = r - dist
        if delta <= 0.0:
            hist_s[p, 0] = 0.0
            hist_s[p, 1] = 0.0
            hist_s[p, 2] = 0.0
            if with_rolling:
                hist_r[p, 0] = 0.0
                hist_r[p, 1] = 0.0
                hist_r[p, 2] = 0.0
            out_fc[p, 0] = 0.0
            out_fc[p, 1] = 0.0
            out_fc[p, 2] = 0.0
            continue
        nx = -wall_normal[w, 0]
        ny = -wall_normal[w, 1]
        nz = -wall_normal[w, 2]
        a_i = r - 0.5 * delta
        dvx = wall_vel[w, 0] - vel[i, 0]
        dvy = wall_vel[w, 1] - vel[i, 1]
        dvz = wall_vel[w, 2] - vel[i, 2]
        wix = angvel[i, 0]
        wiy = angvel[i, 1]
        wiz = angvel[i, 2]
        k_n, k_s, tan_phi, k_r, eta_r = pair_parameters(r, material[i], r, wall_mat[w], young,
                                                        ratio, tanf, beta, eta)
        pr = p if with_rolling else 0
        hsx = hist_s[p, 0]
        hsy = hist_s[p, 1]
        hsz = hist_s[p, 2]
        hrx = hist_r[pr, 0]
        hry = hist_r[pr, 1]
        hrz = hist_r[pr, 2]
        share = 1.0
        if trapezoid:
            # the step before: the same normal, overlap δ + dt·dv·n (sphere and wall at
            # x − v·dt)
            b_i = a_i - 0.5 * dt * (dvx * nx + dvy * ny + dvz * nz)
            hsx, hsy, hsz = shear_half_increment(nx, ny, nz, b_i, 0.0, dvx, dvy, dvz, wix,
                                                 wiy, wiz, 0.0, 0.0, 0.0, k_s, dt, hsx, hsy,
                                                 hsz)
            if with_rolling and k_r > 0.0:
                hrx, hry, hrz = rolling_half_increment(nx, ny, nz, wix, wiy, wiz, 0.0, 0.0,
                                                       0.0, k_r, dt, hrx, hry, hrz)
            share = 0.5
        fn, fsx, fsy, fsz, mrx, mry, mrz = linear_contact_values(
            nx, ny, nz, delta, a_i, 0.0, dvx, dvy, dvz, wix, wiy, wiz, 0.0, 0.0, 0.0,
            k_n, k_s, tan_phi, k_r, eta_r, dt, hsx, hsy, hsz, hrx, hry, hrz, with_rolling,
            share)
        hist_s[p, 0] = fsx
        hist_s[p, 1] = fsy
        hist_s[p, 2] = fsz
        if with_rolling and k_r > 0.0:
            hist_r[p, 0] = mrx
            hist_r[p, 1] = mry
            hist_r[p, 2] = mrz
        fx = fsx - fn * nx
        fy = fsy - fn * ny
        fz = fsz - fn * nz
        out_force[i, 0] += fx
        out_force[i, 1] += fy
        out_force[i, 2] += fz
        out_fc[p, 0] = fx
        out_fc[p, 1] = fy
        out_fc[p, 2] = fz
        out_torque[i, 0] += a_i * (ny * fsz - nz * fsy) + mrx
        out_torque[i, 1] += a_i * (nz * fsx - nx * fsz) + mry
        out_torque[i, 2] += a_i * (nx * fsy - ny * fsx) + mrz


@njit(cache=True)
def sum_wall_forces(wall_id, n_wc, fc, out_wall_force):
    """``out_wall_force[w] = −Σ fc[p]`` over the contacts of wall w, in contact order."""
    out_wall_force[:, :] = 0.0
    for p in range(n_wc):
        w = wall_id[p]
        out_wall_force[w, 0] -= fc[p, 0]
        out_wall_force[w, 1] -= fc[p, 1]
        out_wall_force[w, 2] -= fc[p, 2]


@njit(cache=True)
def wall_forces(pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta,
                wall_point, wall_normal, wall_vel, wall_mat, wall_sphere, wall_id, n_wc,
                hist_s, hist_r, with_rolling, trapezoid, dt, out_force, out_torque, fc, out_wall_force):
    """Add every sphere–plane contact force (:func:`wall_range`); ``out_wall_force``
    (n_w, 3) receives the force on each wall; ``fc`` (n_wc, 3) is scratch."""
    wall_range(0, n_wc, pos, vel, angvel, radius, material, young, ratio,
               tanf, beta, eta, wall_point, wall_normal, wall_vel, wall_mat, wall_sphere,
               wall_id, hist_s, hist_r, with_rolling, trapezoid, dt, out_force, out_torque, fc)
    sum_wall_forces(wall_id, n_wc, fc, out_wall_force)
