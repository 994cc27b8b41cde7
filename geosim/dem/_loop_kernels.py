"""The fused DE time loop: contact forces, wall forces and integration, step after step,
until the neighbour list must be rebuilt (status code back to Python, which rebuilds and
re-enters). Nothing is allocated inside.

One step is two passes over the chunks of the neighbour list (see
``geosim.dem.neighbours``). The leftover pairs go first, serially; then the even chunks'
pairs in parallel; then the odd chunks' pairs, and the task that has done odd chunk k
also finishes the spheres of chunks k and k+1: their sums are complete then, since only
chunks k−1 and k write to chunk k. Chunk 0, complete after the first pass, is finished by
the last odd task, so that each thread's half of the tasks finishes half of the chunks.
Finishing a chunk adds its wall contacts, integrates it and measures its displacement for
the next step's Verlet check while its data are still in cache. Each sphere's force is
therefore summed in the order of ``sphere_forces_*`` followed by ``wall_forces``, and the
trajectory is the one of the separate pieces (``DESolver.compute_forces``/``advance``),
bit for bit; the step has two parallel regions, and no integrator sweep of its own.
"""

from __future__ import annotations

import math

from numba import njit, prange

from geosim.dem._contact_kernels import chunk_pairs, leftover_pairs, sum_wall_forces, wall_range
from geosim.dem._integrate_kernels import leapfrog_range
from geosim.dem._neigh_kernels import (
    _max_of,
    max_disp_range,
    max_displacement_sq_parallel,
    max_displacement_sq_serial,
)

LOOP_DONE = 0
LOOP_REBUILD = 1
LOOP_NONFINITE = 2


@njit(cache=True)
def _finish(lo, hi, chunk_sphere_start, chunk_wall_start, pos, vel, angvel, force, torque,
            radius, mass, inertia, material, active, young, ratio, tanf, beta, eta, damping,
            wall_point, wall_normal, wall_vel, wall_mat, wall_sphere, wall_id, wall_hist_s,
            wall_hist_r, wall_fc, with_rolling, trapezoid, gx, gy, gz, dt, pos_ref, out_disp, out_bad):
    """Chunks ``lo ≤ m < hi``: wall contacts, integration, and the largest displacement²
    (``out_disp[m]``) and non-finite flag (``out_bad[m]``) of their spheres."""
    for m in range(lo, hi):
        i0 = chunk_sphere_start[m]
        i1 = chunk_sphere_start[m + 1]
        wall_range(chunk_wall_start[m], chunk_wall_start[m + 1], pos, vel, angvel, radius,
                   material, young, ratio, tanf, beta, eta, wall_point, wall_normal, wall_vel,
                   wall_mat, wall_sphere, wall_id, wall_hist_s, wall_hist_r, with_rolling, trapezoid, dt,
                   force, torque, wall_fc)
        out_bad[m] = leapfrog_range(i0, i1, pos, vel, angvel, force, torque, mass, inertia,
                                    material, active, damping, gx, gy, gz, dt)
        out_disp[m] = max_disp_range(i0, i1, pos, pos_ref, active)


@njit(cache=True, inline="always")
def _finished_by(k, n_chunks):
    """Chunks ``[lo, hi)`` finished by the task of odd chunk k, and whether it also
    finishes chunk 0 (the last odd task does)."""
    return k, min(k + 2, n_chunks), k + 2 >= n_chunks


@njit(cache=True, parallel=True)
def step_parallel(pos, vel, angvel, force, torque, radius, mass, inertia, material, active,
                  young, ratio, tanf, beta, eta, damping, pair_i, pair_j, chunk_pair_start,
                  n_chunks, hist_s, hist_r, with_rolling, trapezoid, chunk_sphere_start,
                  chunk_wall_start, wall_point, wall_normal, wall_vel, wall_mat, wall_sphere,
                  wall_id, n_wc, wall_hist_s, wall_hist_r, wall_fc, out_wall_force, gx, gy,
                  gz, dt, pos_ref, out_disp, out_bad):
    """One step: sphere and wall forces and integration (eqs. 4–18, 27–28).

    Parameters as in ``sphere_forces_parallel``, ``wall_forces`` and ``leapfrog_parallel``,
    and from the neighbour list ``chunk_sphere_start`` (n_chunks + 1,) and
    ``chunk_wall_start`` (n_chunks + 1,), each chunk's spheres and wall contacts;
    ``wall_fc`` (n_wc, 3) is scratch. ``out_disp`` (n_chunks,) receives each chunk's
    largest ``|x − x_ref|²`` after the step, ``out_bad`` (n_chunks,) whether a position
    there is not finite.
    """
    leftover_pairs(pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta, pair_i,
                   pair_j, chunk_pair_start, hist_s, hist_r, with_rolling, trapezoid, dt, force, torque)
    for t in prange((n_chunks + 1) // 2):
        chunk_pairs(2 * t, pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta,
                    pair_i, pair_j, chunk_pair_start, hist_s, hist_r, with_rolling, trapezoid, dt, force,
                    torque)
    for t in prange(n_chunks // 2):
        k = 2 * t + 1
        chunk_pairs(k, pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta,
                    pair_i, pair_j, chunk_pair_start, hist_s, hist_r, with_rolling, trapezoid, dt, force,
                    torque)
        lo, hi, first = _finished_by(k, n_chunks)
        _finish(lo, hi, chunk_sphere_start, chunk_wall_start, pos, vel, angvel, force, torque,
                radius, mass, inertia, material, active, young, ratio, tanf, beta, eta,
                damping, wall_point, wall_normal, wall_vel, wall_mat, wall_sphere, wall_id,
                wall_hist_s, wall_hist_r, wall_fc, with_rolling, trapezoid, gx, gy, gz, dt, pos_ref,
                out_disp, out_bad)
        if first:
            _finish(0, 1, chunk_sphere_start, chunk_wall_start, pos, vel, angvel, force,
                    torque, radius, mass, inertia, material, active, young, ratio, tanf, beta,
                    eta, damping, wall_point, wall_normal, wall_vel, wall_mat, wall_sphere,
                    wall_id, wall_hist_s, wall_hist_r, wall_fc, with_rolling, trapezoid, gx,
                    gy, gz, dt, pos_ref, out_disp, out_bad)
    if n_chunks == 1:
        _finish(0, 1, chunk_sphere_start, chunk_wall_start, pos, vel, angvel, force, torque,
                radius, mass, inertia, material, active, young, ratio, tanf, beta, eta,
                damping, wall_point, wall_normal, wall_vel, wall_mat, wall_sphere, wall_id,
                wall_hist_s, wall_hist_r, wall_fc, with_rolling, trapezoid, gx, gy, gz, dt, pos_ref,
                out_disp, out_bad)
    sum_wall_forces(wall_id, n_wc, wall_fc, out_wall_force)


@njit(cache=True)
def step_serial(pos, vel, angvel, force, torque, radius, mass, inertia, material, active,
                young, ratio, tanf, beta, eta, damping, pair_i, pair_j, chunk_pair_start,
                n_chunks, hist_s, hist_r, with_rolling, trapezoid, chunk_sphere_start, chunk_wall_start,
                wall_point, wall_normal, wall_vel, wall_mat, wall_sphere, wall_id, n_wc,
                wall_hist_s, wall_hist_r, wall_fc, out_wall_force, gx, gy, gz, dt, pos_ref,
                out_disp, out_bad):
    """Single-thread twin of :func:`step_parallel` (same order, same sums)."""
    leftover_pairs(pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta, pair_i,
                   pair_j, chunk_pair_start, hist_s, hist_r, with_rolling, trapezoid, dt, force, torque)
    for t in range((n_chunks + 1) // 2):
        chunk_pairs(2 * t, pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta,
                    pair_i, pair_j, chunk_pair_start, hist_s, hist_r, with_rolling, trapezoid, dt, force,
                    torque)
    for t in range(n_chunks // 2):
        k = 2 * t + 1
        chunk_pairs(k, pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta,
                    pair_i, pair_j, chunk_pair_start, hist_s, hist_r, with_rolling, trapezoid, dt, force,
                    torque)
        lo, hi, first = _finished_by(k, n_chunks)
        _finish(lo, hi, chunk_sphere_start, chunk_wall_start, pos, vel, angvel, force, torque,
                radius, mass, inertia, material, active, young, ratio, tanf, beta, eta,
                damping, wall_point, wall_normal, wall_vel, wall_mat, wall_sphere, wall_id,
                wall_hist_s, wall_hist_r, wall_fc, with_rolling, trapezoid, gx, gy, gz, dt, pos_ref,
                out_disp, out_bad)
        if first:
            _finish(0, 1, chunk_sphere_start, chunk_wall_start, pos, vel, angvel, force,
                    torque, radius, mass, inertia, material, active, young, ratio, tanf, beta,
                    eta, damping, wall_point, wall_normal, wall_vel, wall_mat, wall_sphere,
                    wall_id, wall_hist_s, wall_hist_r, wall_fc, with_rolling, trapezoid, gx,
                    gy, gz, dt, pos_ref, out_disp, out_bad)
    if n_chunks == 1:
        _finish(0, 1, chunk_sphere_start, chunk_wall_start, pos, vel, angvel, force, torque,
                radius, mass, inertia, material, active, young, ratio, tanf, beta, eta,
                damping, wall_point, wall_normal, wall_vel, wall_mat, wall_sphere, wall_id,
                wall_hist_s, wall_hist_r, wall_fc, with_rolling, trapezoid, gx, gy, gz, dt, pos_ref,
                out_disp, out_bad)
    sum_wall_forces(wall_id, n_wc, wall_fc, out_wall_force)


@njit(cache=True)
def run_steps(max_steps, parallel, skin, pos_ref, wall_ref,
              pos, vel, angvel, force, torque, radius, mass, inertia, material, active,
              young, ratio, tanf, beta, eta, damping,
              pair_i, pair_j, chunk_pair_start, n_chunks, hist_s, hist_r,
              with_rolling, trapezoid, chunk_sphere_start, chunk_wall_start,
              wall_point, wall_normal, wall_vel, wall_mat, wall_sphere, wall_id, n_wc,
              wall_hist_s, wall_hist_r, wall_fc, out_wall_force,
              gx, gy, gz, dt, n_blocks, block_f, chunk_disp, chunk_bad):
    """Up to ``max_steps`` steps; returns ``(steps_done, status)``.

    Before each step the Verlet criterion is checked (a sphere moved more than skin/2,
    or a sphere and a wall together more than the skin): then ``LOOP_REBUILD`` is returned
    without stepping. ``LOOP_NONFINITE`` reports a non-finite position after a step.
    The displacements of the check after the first are those measured as each chunk was
    integrated (``chunk_disp``, (n_chunks,)); the first is a pass of its own over
    ``n_blocks`` blocks (``block_f``).
    """
    n_w = wall_point.shape[0]
    for k in range(max_steps):
        if k > 0:
            d2 = _max_of(chunk_disp, n_chunks)
        elif parallel:
            d2 = max_displacement_sq_parallel(pos, pos_ref, active, n_blocks, block_f)
        else:
            d2 = max_displacement_sq_serial(pos, pos_ref, active, n_blocks, block_f)
        if not d2 < math.inf:
            return k, LOOP_REBUILD
        d = math.sqrt(d2)
        w2 = 0.0
        for w in range(n_w):
            e2 = ((wall_point[w, 0] - wall_ref[w, 0]) ** 2 + (wall_point[w, 1] - wall_ref[w, 1])
                  ** 2 + (wall_point[w, 2] - wall_ref[w, 2]) ** 2)
            w2 = max(w2, e2)
        if 2.0 * d > skin or d + math.sqrt(w2) > skin:
            return k, LOOP_REBUILD
        if parallel:
            step_parallel(pos, vel, angvel, force, torque, radius, mass, inertia, material,
                          active, young, ratio, tanf, beta, eta, damping, pair_i, pair_j,
                          chunk_pair_start, n_chunks, hist_s, hist_r, with_rolling, trapezoid,
                          chunk_sphere_start, chunk_wall_start, wall_point, wall_normal, wall_vel,
                          wall_mat, wall_sphere, wall_id, n_wc, wall_hist_s, wall_hist_r, wall_fc,
                          out_wall_force, gx, gy, gz, dt, pos_ref, chunk_disp, chunk_bad)
        else:
            step_serial(pos, vel, angvel, force, torque, radius, mass, inertia, material,
                        active, young, ratio, tanf, beta, eta, damping, pair_i, pair_j,
                        chunk_pair_start, n_chunks, hist_s, hist_r, with_rolling, trapezoid,
                        chunk_sphere_start, chunk_wall_start, wall_point, wall_normal, wall_vel,
                        wall_mat, wall_sphere, wall_id, n_wc, wall_hist_s, wall_hist_r, wall_fc,
                        out_wall_force, gx, gy, gz, dt, pos_ref, chunk_disp, chunk_bad)
        for w in range(n_w):
            for c in range(3):
                wall_point[w, c] += dt * wall_vel[w, c]
        for c in range(n_chunks):
            if chunk_bad[c]:
                return k + 1, LOOP_NONFINITE
    return max_steps, LOOP_DONE
