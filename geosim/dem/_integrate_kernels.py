"""Numba kernels of the central-difference integrator with Cundall damping, and the DE
stable-time-step bound."""

from __future__ import annotations

import math

from numba import njit, prange

from geosim.dem.law import pair_parameters

#: status bits returned by :func:`leapfrog`
STATUS_OK = 0
STATUS_NONFINITE = 1


@njit(cache=True, inline="always")
def _damped(a, v, dt, lam):
    """Cundall non-viscous damping of one component: ``a·(1 − λ·sgn(a·(v + a·dt/2)))``.

    Written with the sign as a number rather than as branches on it: the sign of each
    component is as good as random, and the mispredicted branches cost the integrator
    about a fifth of its time (0.91 → 0.75 ms for 50k spheres). The same values bit for
    bit: ``1 − λ·1 = 1 − λ``, ``1 − λ·(−1) = 1 + λ``, ``a·(1 − λ·0) = a``.
    """
    s = a * (v + 0.5 * dt * a)
    sgn = (1.0 if s > 0.0 else 0.0) - (1.0 if s < 0.0 else 0.0)
    return a * (1.0 - lam * sgn)


@njit(cache=True, inline="always")
def leapfrog_range(i0, i1, pos, vel, angvel, force, torque, mass, inertia, material, active,
                   damping, gx, gy, gz, dt):
    """The step of :func:`leapfrog_parallel` for the active spheres ``i0 ≤ i < i1``;
    returns 1 if an updated position is not finite, else 0."""
    bad = 0
    for i in range(i0, i1):
        if not active[i]:
            continue
        lam = damping[material[i]]
        im = 1.0 / mass[i]
        ii = 1.0 / inertia[i]
        g = (gx, gy, gz)
        for c in range(3):
            a = force[i, c] * im + g[c]
            if lam > 0.0:
                a = _damped(a, vel[i, c], dt, lam)
            vel[i, c] += dt * a
            pos[i, c] += dt * vel[i, c]
            al = torque[i, c] * ii
            if lam > 0.0:
                al = _damped(al, angvel[i, c], dt, lam)
            angvel[i, c] += dt * al
            force[i, c] = 0.0
            torque[i, c] = 0.0
        if not (math.isfinite(pos[i, 0]) and math.isfinite(pos[i, 1])
                and math.isfinite(pos[i, 2])):
            bad = 1
    return bad


@njit(cache=True, inline="always")
def _leapfrog_block(b, pos, vel, angvel, force, torque, mass, inertia, material, active,
                    damping, gx, gy, gz, dt, n_blocks, out_block):
    n = pos.shape[0]
    out_block[b] = leapfrog_range(b * n // n_blocks, (b + 1) * n // n_blocks, pos, vel,
                                  angvel, force, torque, mass, inertia, material, active,
                                  damping, gx, gy, gz, dt)


@njit(cache=True, inline="always")
def _status(out_block, n_blocks):
    for b in range(n_blocks):
        if out_block[b]:
            return STATUS_NONFINITE
    return STATUS_OK


@njit(cache=True, parallel=True)
def leapfrog_parallel(pos, vel, angvel, force, torque, mass, inertia, material, active,
                      damping, gx, gy, gz, dt, n_blocks, out_block):
    """One central-difference step (eqs. 16–18, 27–28) for every active sphere.

    ``a = (f/m + g)``, damped per component with ``c_f = damping[material]``:
    ``a ← a·(1 − c·sgn(a·(v + a·dt/2)))``; ``v ← v + a·dt``, ``x ← x + v·dt``; likewise
    ``α = M/I`` and ``ω ← ω + α·dt`` (spheres: orientation is not needed). Gravity is
    damped with the contact force, as in eq. 27 where ``f`` is the total force (YADE's
    ``dampGravity=True``). ``force`` and ``torque`` are reset to zero afterwards.

    Parameters
    ----------
    pos, vel, angvel, force, torque : float64 (n, 3)
    mass, inertia : float64 (n,); material : int32 (n,); active : bool (n,)
    damping : float64 (n_mat,)
    gx, gy, gz : float, m/s²
    dt : float, s
    n_blocks : int; out_block : int64 (n_blocks,) scratch

    Returns
    -------
    int
        ``STATUS_NONFINITE`` if any updated position is not finite, else ``STATUS_OK``.
    """
    for b in prange(n_blocks):
        _leapfrog_block(b, pos, vel, angvel, force, torque, mass, inertia, material, active,
                        damping, gx, gy, gz, dt, n_blocks, out_block)
    return _status(out_block, n_blocks)


@njit(cache=True)
def leapfrog_serial(pos, vel, angvel, force, torque, mass, inertia, material, active,
                    damping, gx, gy, gz, dt, n_blocks, out_block):
    """Single-thread twin of :func:`leapfrog_parallel`."""
    for b in range(n_blocks):
        _leapfrog_block(b, pos, vel, angvel, force, torque, mass, inertia, material, active,
                        damping, gx, gy, gz, dt, n_blocks, out_block)
    return _status(out_block, n_blocks)


@njit(cache=True, inline="always")
def _rho(k_n, k_s, m, inertia, r):
    """Largest mass-normalised stiffness one contact spring puts on one body."""
    return max(k_n / m, k_s * (1.0 / m + r * r / inertia))


@njit(cache=True)
def _rates_range(p0, p1, radius, mass, inertia, material, young, ratio, tanf, beta, eta,
                 pair_i, pair_j, out_rate):
    for p in range(p0, p1):
        i = pair_i[p]
        j = pair_j[p]
        k_n, k_s, _t, k_r, _e = pair_parameters(radius[i], material[i], radius[j], material[j],
                                                young, ratio, tanf, beta, eta)
        rho_i = _rho(k_n, k_s, mass[i], inertia[i], radius[i])
        rho_j = _rho(k_n, k_s, mass[j], inertia[j], radius[j])
        cross = math.sqrt(rho_i * rho_j)
        rcross = k_r / math.sqrt(inertia[i] * inertia[j])
        out_rate[i] += rho_i + cross + k_r / inertia[i] + rcross
        out_rate[j] += rho_j + cross + k_r / inertia[j] + rcross


@njit(cache=True, parallel=True)
def gerschgorin_rates(radius, mass, inertia, material, active, young, ratio, tanf, beta, eta,
                      pair_i, pair_j, chunk_pair_start, n_chunks, wall_sphere, wall_id, n_wc,
                      wall_mat, out_rate):
    """Per-sphere upper bound of the largest eigenvalue of M⁻¹K (eqs. 19–21).

    Block Gerschgorin on ``M^-1/2 K M^-1/2`` with one 6×6 block (translation, rotation)
    per sphere. A contact maps the dofs of body b to the relative displacement at the
    contact point through ``S_b = [I/√m_b, −a_b[n]×/√I_b]``, so its diagonal block has norm
    ``ρ_b = max(K_n/m_b, K_s(1/m_b + a_b²/I_b))`` and its off-diagonal block at most
    ``√(ρ_i ρ_j)``; the rolling spring adds ``k_r/I_i + k_r/√(I_i I_j)``. With ``a_b ≤ r_b``:

    ``λ_i ≤ Σ_c (ρ_i + √(ρ_i ρ_j)) + Σ_c k_r (1/I_i + 1/√(I_i I_j))``;
    a wall contributes its diagonal terms only. Two spheres on a normal spring give the
    exact ``2K_n/m``. ``out_rate`` (n,) receives ``λ_i`` (1/s²).

    The pairs are visited as the force loop visits them (``chunk_pair_start``: leftover
    serially, then even and odd chunks in parallel), so the sums do not depend on the
    number of threads.
    """
    n = radius.shape[0]
    out_rate[:] = 0.0
    _rates_range(chunk_pair_start[0], chunk_pair_start[1], radius, mass, inertia, material,
                 young, ratio, tanf, beta, eta, pair_i, pair_j, out_rate)
    for colour in range(2):
        for t in prange((n_chunks - colour + 1) // 2):
            k = colour + 2 * t
            _rates_range(chunk_pair_start[k + 1], chunk_pair_start[k + 2], radius, mass,
                         inertia, material, young, ratio, tanf, beta, eta, pair_i, pair_j,
                         out_rate)
    for p in range(n_wc):
        i = wall_sphere[p]
        k_n, k_s, _t, k_r, _e = pair_parameters(radius[i], material[i], radius[i],
                                                wall_mat[wall_id[p]], young, ratio, tanf,
                                                beta, eta)
        out_rate[i] += _rho(k_n, k_s, mass[i], inertia[i], radius[i]) + k_r / inertia[i]
    for i in range(n):
        if not active[i]:
            out_rate[i] = 0.0
