"""The fused DE time loop: contact forces, wall forces and integration, step after step,
until the neighbour list must be rebuilt (status code back to Python, which rebuilds and
re-enters). Nothing is allocated inside.

One step visits the pairs as ``sphere_forces_parallel`` does (chunks of colour 0, 1, 2,
then the leftover pairs) but integrates on the way: chunk m's sums are complete once
chunks m−1, m and m+1 are done, so the task that has done chunk c of the last colour
also finishes chunks c−1, c and c+1 (and those at the two ends next to them): adds their
wall contacts, integrates them and measures their displacement for the next step's Verlet
check while they are in cache. The spheres of leftover pairs (``late``, a few dozen) are
finished after the leftover pairs. Each sphere's force is therefore summed in the same
order as by ``sphere_forces_*`` followed by ``wall_forces``, and the trajectory is the
one of the separate pieces (``DESolver.compute_forces``/``advance``), bit for bit; the
step has three parallel regions instead of four, and no integrator sweep of its own.
"""

from __future__ import annotations

import math

from numba import njit, prange

from geosim.dem._contact_kernels import _chunk, _leftover, sum_wall_forces, wall_range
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
def _finish(i0, i1, w0, w1, skip, use_skip, pos, vel, angvel, force, torque, radius, mass,
            inertia, material, active, young, ratio, tanf, beta, eta, damping, wall_point,
            wall_normal, wall_vel, wall_mat, wall_sphere, wall_id, wall_hist_s, wall_hist_r,
            wall_fc, with_rolling, trapezoid, gx, gy, gz, dt, pos_ref):
    """Wall contacts ``[w0, w1)``, then integration of spheres ``[i0, i1)`` (with
    ``use_skip``, not those with ``skip[i]``). Returns (largest displacement², bad)."""
    wall_range(w0, w1, skip, use_skip, pos, vel, angvel, radius, material, young, ratio, tanf,
               beta, eta, wall_point, wall_normal, wall_vel, wall_mat, wall_sphere, wall_id,
               wall_hist_s, wall_hist_r, with_rolling, trapezoid, dt, force, torque, wall_fc)
    bad = leapfrog_range(i0, i1, skip, use_skip, pos, vel, angvel, force, torque, mass,
                         inertia, material, active, damping, gx, gy, gz, dt)
    return max_disp_range(i0, i1, skip, use_skip, pos, pos_ref, active), bad


@njit(cache=True, inline="always")
def _finished_by(c, n_chunks):
    """Chunks ``[lo, hi)`` finished by the task of chunk c (c ≡ 2 mod 3)."""
    last = 2 + 3 * ((n_chunks - 3) // 3)
    lo = 0 if c == 2 else c - 1
    hi = n_chunks if c == last else min(c + 2, n_chunks)
    return lo, hi


@njit(cache=True)
def _finish_chunks(lo, hi, chunk_sphere_start, chunk_wall_start, late, pos, vel, angvel,
                   force, torque, radius, mass, inertia, material, active, young, ratio, tanf,
                   beta, eta, damping, wall_point, wall_normal, wall_vel, wall_mat,
                   wall_sphere, wall_id, wall_hist_s, wall_hist_r, wall_fc, with_rolling, trapezoid,
                   gx, gy, gz, dt, pos_ref, out_disp, out_bad):
    for m in range(lo, hi):
        d2, bad = _finish(chunk_sphere_start[m], chunk_sphere_start[m + 1], chunk_wall_start[m],
                          chunk_wall_start[m + 1], late, True, pos, vel, angvel, force,
                          torque, radius, mass, inertia, material, active, young, ratio, tanf,
                          beta, eta, damping, wall_point, wall_normal, wall_vel, wall_mat,
                          wall_sphere, wall_id, wall_hist_s, wall_hist_r, wall_fc,
                          with_rolling, trapezoid, gx, gy, gz, dt, pos_ref)
        out_disp[m] = d2
        out_bad[m] = bad


@njit(cache=True)
def _finish_late(n_chunks, late_idx, late_wall_lo, late_wall_hi, late, pos, vel, angvel,
                 force, torque, radius, mass, inertia, material, active, young, ratio, tanf, beta, eta,
                 damping, wall_point, wall_normal, wall_vel, wall_mat, wall_sphere, wall_id,
                 wall_hist_s, wall_hist_r, wall_fc, with_rolling, trapezoid, gx, gy, gz, dt, pos_ref,
                 out_disp, out_bad):
    """The spheres of leftover pairs, after those pairs: into ``out_disp[n_chunks]``."""
    m = 0.0
    b = 0
    for q in range(late_idx.shape[0]):
        i = late_idx[q]
        d2, bad = _finish(i, i + 1, late_wall_lo[q], late_wall_hi[q], late, False,
                          pos, vel, angvel, force, torque, radius, mass, inertia, material,
                          active, young, ratio, tanf, beta, eta, damping, wall_point,
                          wall_normal, wall_vel, wall_mat, wall_sphere, wall_id, wall_hist_s,
                          wall_hist_r, wall_fc, with_rolling, trapezoid, gx, gy, gz, dt, pos_ref)
        if not d2 <= m:
            m = d2
        b = max(b, bad)
    out_disp[n_chunks] = m
    out_bad[n_chunks] = b


@njit(cache=True, parallel=True)
def step_parallel(pos, vel, angvel, force, torque, radius, mass, inertia, material, active,
                  young, ratio, tanf, beta, eta, damping, pair_i, pair_j, chunk_pair_start,
                  n_chunks, leftover, hist_s, hist_r, with_rolling, trapezoid, chunk_sphere_start,
                  chunk_wall_start, late, late_idx, late_wall_lo, late_wall_hi, wall_point,
                  wall_normal, wall_vel, wall_mat, wall_sphere, wall_id, n_wc, wall_hist_s, wall_hist_r,
                  wall_fc, out_wall_force, gx, gy, gz, dt, pos_ref, out_disp, out_bad):
    """One step: sphere and wall forces and integration (eqs. 4–18, 27–28).

    Parameters as in ``sphere_forces_parallel``, ``wall_forces`` and ``leapfrog_parallel``,
    and from the neighbour list: ``chunk_sphere_start`` (n_chunks + 1,) and
    ``chunk_wall_start`` (n_chunks + 1,), each chunk's spheres and wall contacts;
    ``late`` (n,) bool, the spheres of leftover pairs, ``late_idx`` (n_late,) their
    indices and ``[late_wall_lo[q], late_wall_hi[q])`` their wall contacts; ``wall_fc``
    (n_wc, 3) scratch. ``out_disp`` (n_chunks + 1,) receives each chunk's (and, last, the
    late spheres') largest ``|x − x_ref|²`` after the step, ``out_bad`` whether a position
    there is not finite.
    """
    for colour in range(2):
        for t in prange((n_chunks - colour + 2) // 3):
            _chunk(colour + 3 * t, pos, vel, angvel, radius, material, young, ratio, tanf,
                   beta, eta, pair_i, pair_j, chunk_pair_start, n_chunks, leftover, hist_s,
                   hist_r, with_rolling, trapezoid, dt, force, torque)
    for t in prange(n_chunks // 3):
        c = 2 + 3 * t
        _chunk(c, pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta, pair_i,
               pair_j, chunk_pair_start, n_chunks, leftover, hist_s, hist_r, with_rolling, trapezoid, dt,
               force, torque)
        lo, hi = _finished_by(c, n_chunks)
        _finish_chunks(lo, hi, chunk_sphere_start, chunk_wall_start, late, pos, vel, angvel,
                       force, torque, radius, mass, inertia, material, active, young, ratio,
                       tanf, beta, eta, damping, wall_point, wall_normal, wall_vel, wall_mat,
                       wall_sphere, wall_id, wall_hist_s, wall_hist_r, wall_fc, with_rolling, trapezoid,
                       gx, gy, gz, dt, pos_ref, out_disp, out_bad)
    if n_chunks < 3:
        _finish_chunks(0, n_chunks, chunk_sphere_start, chunk_wall_start, late, pos, vel,
                       angvel, force, torque, radius, mass, inertia, material, active, young,
                       ratio, tanf, beta, eta, damping, wall_point, wall_normal, wall_vel,
                       wall_mat, wall_sphere, wall_id, wall_hist_s, wall_hist_r, wall_fc,
                       with_rolling, trapezoid, gx, gy, gz, dt, pos_ref, out_disp, out_bad)
    _leftover(pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta, pair_i,
              pair_j, leftover, hist_s, hist_r, with_rolling, trapezoid, dt, force, torque)
    _finish_late(n_chunks, late_idx, late_wall_lo, late_wall_hi, late, pos, vel, angvel,
                 force, torque, radius, mass, inertia, material, active, young, ratio, tanf, beta, eta,
                 damping, wall_point, wall_normal, wall_vel, wall_mat, wall_sphere, wall_id,
                 wall_hist_s, wall_hist_r, wall_fc, with_rolling, trapezoid, gx, gy, gz, dt, pos_ref,
                 out_disp, out_bad)
    sum_wall_forces(wall_id, n_wc, wall_fc, out_wall_force)


@njit(cache=True)
def step_serial(pos, vel, angvel, force, torque, radius, mass, inertia, material, active,
                young, ratio, tanf, beta, eta, damping, pair_i, pair_j, chunk_pair_start,
                n_chunks, leftover, hist_s, hist_r, with_rolling, trapezoid, chunk_sphere_start,
                chunk_wall_start, late, late_idx, late_wall_lo, late_wall_hi, wall_point,
                wall_normal, wall_vel, wall_mat, wall_sphere, wall_id, n_wc, wall_hist_s, wall_hist_r,
                wall_fc, out_wall_force, gx, gy, gz, dt, pos_ref, out_disp, out_bad):
    """Single-thread twin of :func:`step_parallel` (same order, same sums)."""
    for colour in range(2):
        for t in range((n_chunks - colour + 2) // 3):
            _chunk(colour + 3 * t, pos, vel, angvel, radius, material, young, ratio, tanf,
                   beta, eta, pair_i, pair_j, chunk_pair_start, n_chunks, leftover, hist_s,
                   hist_r, with_rolling, trapezoid, dt, force, torque)
    for t in range(n_chunks // 3):
        c = 2 + 3 * t
        _chunk(c, pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta, pair_i,
               pair_j, chunk_pair_start, n_chunks, leftover, hist_s, hist_r, with_rolling, trapezoid, dt,
               force, torque)
        lo, hi = _finished_by(c, n_chunks)
        _finish_chunks(lo, hi, chunk_sphere_start, chunk_wall_start, late, pos, vel, angvel,
                       force, torque, radius, mass, inertia, material, active, young, ratio,
                       tanf, beta, eta, damping, wall_point, wall_normal, wall_vel, wall_mat,
                       wall_sphere, wall_id, wall_hist_s, wall_hist_r, wall_fc, with_rolling, trapezoid,
                       gx, gy, gz, dt, pos_ref, out_disp, out_bad)
    if n_chunks < 3:
        _finish_chunks(0, n_chunks, chunk_sphere_start, chunk_wall_start, late, pos, vel,
                       angvel, force, torque, radius, mass, inertia, material, active, young,
                       ratio, tanf, beta, eta, damping, wall_point, wall_normal, wall_vel,
                       wall_mat, wall_sphere, wall_id, wall_hist_s, wall_hist_r, wall_fc,
                       with_rolling, trapezoid, gx, gy, gz, dt, pos_ref, out_disp, out_bad)
    _leftover(pos, vel, angvel, radius, material, young, ratio, tanf, beta, eta, pair_i,
              pair_j, leftover, hist_s, hist_r, with_rolling, trapezoid, dt, force, torque)
    _finish_late(n_chunks, late_idx, late_wall_lo, late_wall_hi, late, pos, vel, angvel,
                 force, torque, radius, mass, inertia, material, active, young, ratio, tanf, beta, eta,
                 damping, wall_point, wall_normal, wall_vel, wall_mat, wall_sphere, wall_id,
                 wall_hist_s, wall_hist_r, wall_fc, with_rolling, trapezoid, gx, gy, gz, dt, pos_ref,
                 out_disp, out_bad)
    sum_wall_forces(wall_id, n_wc, wall_fc, out_wall_force)


@njit(cache=True)
def run_steps(max_steps, parallel, skin, pos_ref, wall_ref,
              pos, vel, angvel, force, torque, radius, mass, inertia, material, active,
              young, ratio, tanf, beta, eta, damping,
              pair_i, pair_j, chunk_pair_start, n_chunks, leftover, hist_s, hist_r,
              with_rolling, trapezoid, chunk_sphere_start, chunk_wall_start, late, late_idx,
              late_wall_lo, late_wall_hi,
              wall_point, wall_normal, wall_vel, wall_mat, wall_sphere, wall_id, n_wc,
              wall_hist_s, wall_hist_r, wall_fc, out_wall_force,
              gx, gy, gz, dt, n_blocks, block_f, chunk_disp, chunk_bad):
    """Up to ``max_steps`` steps; returns ``(steps_done, status)``.

    Before each step the Verlet criterion is checked (a sphere moved more than skin/2,
    or a sphere and a wall together more than the skin): then ``LOOP_REBUILD`` is returned
    without stepping. ``LOOP_NONFINITE`` reports a non-finite position after a step.
    The displacements of the check after the first are those measured as each chunk was
    integrated (``chunk_disp``, (n_chunks + 1,)); the first is a pass of its own over
    ``n_blocks`` blocks (``block_f``).
    """
    n_w = wall_point.shape[0]
    for k in range(max_steps):
        if k > 0:
            d2 = _max_of(chunk_disp, n_chunks + 1)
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
                          chunk_pair_start, n_chunks, leftover, hist_s, hist_r, with_rolling, trapezoid,
                          chunk_sphere_start, chunk_wall_start, late, late_idx,
                          late_wall_lo, late_wall_hi, wall_point, wall_normal, wall_vel,
                          wall_mat, wall_sphere, wall_id, n_wc, wall_hist_s, wall_hist_r, wall_fc,
                          out_wall_force, gx, gy, gz, dt, pos_ref, chunk_disp, chunk_bad)
        else:
            step_serial(pos, vel, angvel, force, torque, radius, mass, inertia, material,
                        active, young, ratio, tanf, beta, eta, damping, pair_i, pair_j,
                        chunk_pair_start, n_chunks, leftover, hist_s, hist_r, with_rolling, trapezoid,
                        chunk_sphere_start, chunk_wall_start, late, late_idx,
                        late_wall_lo, late_wall_hi, wall_point, wall_normal, wall_vel,
                        wall_mat, wall_sphere, wall_id, n_wc, wall_hist_s, wall_hist_r, wall_fc,
                        out_wall_force, gx, gy, gz, dt, pos_ref, chunk_disp, chunk_bad)
        for w in range(n_w):
            for c in range(3):
                wall_point[w, c] += dt * wall_vel[w, c]
        for c in range(n_chunks + 1):
            if chunk_bad[c]:
                return k + 1, LOOP_NONFINITE
    return max_steps, LOOP_DONE
