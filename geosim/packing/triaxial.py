"""Drained triaxial test on a DE sample between six rigid walls (Belheine et al. 2009).

The sample of :mod:`geosim.packing.sample` is compacted isotropically to σ3 inside six
frictionless walls. The four lateral walls then keep σ3 by a servo, and the two axial walls
approach each other at a constant strain rate:

* lateral wall w moves along its inward normal by ``Δx = γ·(σ3 − σ_w)·A_w/k_w`` per step,
  ``k_w = Σ K_n`` over its contacts, γ = 0.5 (a relaxed stiffness servo);
* axial walls: ``v = ε̇·H/2`` each, so ``ε_a = 1 − H/H0``.

Recorded (compression positive): axial strain ε_a, volumetric strain ``ε_v = 1 − V/V0``,
the deviator ``q = σ1 − σ3`` from the wall forces, and the lateral stress actually held.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from geosim.dem import DESolver, box_walls, make_state, unbalanced_force
from geosim.packing.sample import Sample, _materials, _wall_stress

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TriaxialResult:
    """Curves and figures of one test (arrays (k,), compression positive).

    Attributes
    ----------
    axial_strain, volumetric_strain : -
    deviator : Pa
        ``q = σ1 − σ3``.
    lateral : Pa
        Mean lateral wall stress (servo target σ3).
    confinement : Pa
    q_peak : Pa; phi_peak : degrees
        ``sin φ = (σ1 − σ3)/(σ1 + σ3)`` at the peak of q.
    e50 : Pa
        Secant modulus at half the peak deviator, ``q50/ε_a(q50)``.
    poisson : -
        ``ν = (1 − dε_v/dε_a)/2`` from the initial slope (first quarter of the peak).
    dilatancy : degrees
        ``sin ψ = −(dε_v/dε_a)/(2 − dε_v/dε_a)`` from the slope after the peak.
    steps : int; wall_time : float, s
    """

    axial_strain: np.ndarray
    volumetric_strain: np.ndarray
    deviator: np.ndarray
    lateral: np.ndarray
    confinement: float
    q_peak: float
    phi_peak: float
    e50: float
    poisson: float
    dilatancy: float
    steps: int
    wall_time: float


def _box(walls) -> tuple[np.ndarray, np.ndarray]:
    p = walls.point
    return np.array([p[0, 0], p[2, 1], p[4, 2]]), np.array([p[1, 0], p[3, 1], p[5, 2]])


def _wall_stiffness(solver) -> np.ndarray:
    """Σ K_n of the sphere contacts on each wall (N/m), (n_w,)."""
    s, nl, m, w = solver.state, solver.nl, solver.materials, solver.walls
    out = np.zeros(w.n)
    if nl.n_wc == 0:
        return out
    ws, wi = nl.wall_sphere[: nl.n_wc], nl.wall_id[: nl.n_wc]
    dist = np.einsum("ij,ij->i", s.pos[ws] - w.point[wi], w.normal[wi])
    on = dist < s.radius[ws]
    r = s.radius[ws[on]]
    ks = 2.0 * m.young[s.material[ws[on]]] * r
    kw = 2.0 * m.young[w.material[wi[on]]] * r
    np.add.at(out, wi[on], ks * kw / (ks + kw))
    return out


def _servo(walls, solver, ids, target, k_w, integ, size, cap) -> None:
    """Set the velocity of walls ``ids`` so their stress tends to ``target`` (PI servo)."""
    fw = np.abs(np.einsum("ij,ij->i", walls.out_force, walls.normal))
    area = np.array([size[1] * size[2]] * 2 + [size[0] * size[2]] * 2
                    + [size[0] * size[1]] * 2)
    for w in ids:
        if k_w[w] > 0:
            err = (target * area[w] - fw[w]) / k_w[w]
            integ[w] = max(min(integ[w] + 0.02 * err, cap), -cap)
            dx = 0.5 * err + integ[w]
        else:
            dx = 0.1 * cap
        dx = max(min(dx, cap), -cap)
        walls.velocity[w] = walls.normal[w] * dx / solver.dt


#: Crossings of the sample by an elastic wave over which the platens reach their speed.
RAMP_TRANSITS = 10


def _platen_ramp_steps(sample: Sample, kn: float, density: float, dt: float) -> int:
    """Steps over which the axial platens speed up from rest.

    A platen started at full speed v sends a wave of stress ``ρ c v`` into the sample; in a
    small sample with stiff contacts that is of the order of the deviator itself (300
    spheres, k_n = 2.25 GPa, ε̇ = 0.2 /s: a 91 kPa spike in the first 20 steps, which E50
    read as its half-peak). The ramp lasts :data:`RAMP_TRANSITS` crossings of the sample at
    ``c ≈ d̄ √(k/m̄)`` with ``k = k_n r̄`` (two spheres of the mean radius in series).
    """
    r = float(sample.radius.mean())
    m = density * 4.0 / 3.0 * math.pi * r**3
    c = 2.0 * r * math.sqrt(kn * r / m)
    return int(math.ceil(RAMP_TRANSITS * sample.edge / c / dt))


def run_triaxial(sample: Sample, confinement: float, axial_strain: float = 0.1,
                 strain_rate: float = 0.05, micro: dict | None = None,
                 record_every: int = 10, damping: float | None = None,
                 iso_tol: float = 0.01, iso_max_steps: int = 40_000) -> TriaxialResult:
    """Strain-controlled triaxial compression of ``sample`` at lateral stress σ3.

    Two stages. *Isotropic*: all six walls are servo-controlled to σ3 until every axis
    carries σ3 within ``iso_tol`` and the unbalanced-force ratio is below 0.01 (a sample
    compacted with other micro-parameters, or with its mean stress only servo-controlled,
    starts off σ3 or anisotropic). *Shear*: the lateral walls hold σ3, the axial walls
    approach at ε̇ (reached over a short ramp from rest, :func:`_platen_ramp_steps`);
    strains are measured from the end of the isotropic stage.

    Parameters
    ----------
    sample : Sample
        Compacted at (about) ``confinement``.
    confinement : float, Pa
    axial_strain : float
        Final ε_a.
    strain_rate : float, 1/s
        ε̇ of simulated time.
    micro : dict, optional
        Micro-parameters overriding the sample's (``kn``, ``ks_kn``, ``friction``,
        ``rolling_stiffness``, ``rolling_plastic``), the calibration's knobs.
    record_every : int
        Steps between recorded points.
    damping : float, optional
        Cundall damping (default: the sample spec's).
    iso_tol : float
        Relative tolerance on each axis's stress at the end of the isotropic stage.
    iso_max_steps : int
        Step budget of the isotropic stage (the shear starts anyway when it runs out; the
        residual deviator is then subtracted from E50's secant).
    """
    t0 = time.perf_counter()
    spec = sample.spec
    if micro:
        from dataclasses import replace

        spec = replace(spec, **micro)
    mats = _materials(spec, spec.friction, spec.damping if damping is None else damping)
    state = make_state(sample.position, sample.radius, mats, 0)
    walls = box_walls(np.zeros(3), np.full(3, sample.edge), material=1)
    solver = DESolver(state, mats, walls, gravity=(0.0, 0.0, 0.0), sort_every=0,
                      safety=0.5)
    k_w = np.zeros(walls.n)
    integ = np.zeros(walls.n)
    cap = 1e-3 * sample.radius.mean()
    # isotropic stage: six walls to sigma_3
    iso_steps = 0
    while iso_steps < iso_max_steps:
        solver.update_neighbours()
        solver.compute_forces()
        lo, hi = _box(walls)
        size = hi - lo
        if iso_steps % 20 == 0:
            k_w = _wall_stiffness(solver)
        if iso_steps % 50 == 49:
            sig = _wall_stress(walls, size)
            unb = unbalanced_force(state, mats, solver.nl, walls, (0.0, 0.0, 0.0))
            if np.all(np.abs(sig - confinement) < iso_tol * confinement) and unb < 0.01:
                break
        _servo(walls, solver, range(6), confinement, k_w, integ, size, cap)
        solver.advance()
        iso_steps += 1
    walls.velocity[:] = 0.0
    integ[:] = 0.0
    lo, hi = _box(walls)
    size0 = hi - lo
    v0 = float(np.prod(size0))
    n_steps = int(math.ceil(axial_strain / (strain_rate * solver.dt)))
    n_ramp = min(_platen_ramp_steps(sample, spec.kn, spec.density, solver.dt), n_steps // 4)
    n_steps += (n_ramp - 1) // 2  # the ramp's shortfall of strain, (n_ramp + 1)/2 steps
    lateral = [0, 1, 2, 3]
    rec = []
    for k in range(n_steps + 1):
        solver.update_neighbours()
        solver.compute_forces()
        lo, hi = _box(walls)
        size = hi - lo
        sig = _wall_stress(walls, size)
        if k % 20 == 0:
            k_w = _wall_stiffness(solver)
        if k % record_every == 0 or k == n_steps:
            rec.append((1.0 - size[2] / size0[2], 1.0 - float(np.prod(size)) / v0,
                        sig[2] - 0.5 * (sig[0] + sig[1]), 0.5 * (sig[0] + sig[1])))
        _servo(walls, solver, lateral, confinement, k_w, integ, size, cap)
        v_ax = 0.5 * strain_rate * size0[2] * min(1.0, (k + 1) / max(n_ramp, 1))
        walls.velocity[4] = walls.normal[4] * v_ax
        walls.velocity[5] = walls.normal[5] * v_ax
        solver.advance()
    ea, ev, q, lat = (np.array(c) for c in zip(*rec, strict=True))
    log.info("triaxial: isotropic stage %d steps, shear %d steps (dt %.3g s)", iso_steps,
             n_steps + 1, solver.dt)
    return _figures(ea, ev, q, lat, confinement, iso_steps + n_steps + 1,
                    time.perf_counter() - t0)


#: Axial-strain window of the moving average applied before reading the peak and E50.
SMOOTH_STRAIN = 1e-4


def smooth(ea: np.ndarray, y: np.ndarray, window: float = SMOOTH_STRAIN) -> np.ndarray:
    """Moving average of ``y`` over an axial-strain window (points assumed evenly spaced)."""
    if ea.size < 3 or ea[-1] <= ea[0]:
        return y.copy()
    de = (ea[-1] - ea[0]) / (ea.size - 1)
    m = max(1, int(round(window / de)))
    if m <= 1:
        return y.copy()
    kern = np.ones(m) / m
    pad = np.concatenate([np.full(m // 2, y[0]), y, np.full(m - 1 - m // 2, y[-1])])
    return np.convolve(pad, kern, mode="valid")


def secant_e50(ea: np.ndarray, q: np.ndarray, q_peak: float, i_peak: int,
               band: tuple[float, float] = (0.25, 0.75)) -> float:
    """Secant modulus at half the peak, from a fit of the first rise of the curve.

    ``q0 = q[0]`` is the deviator left by the isotropic stage (≈ 0). The points before the
    first crossing of ``q0 + band[1]·(q_peak − q0)`` whose deviator lies in the band are
    fitted by a cubic ``ε_a(q)``; ε50 is its value at ``q50 = q0 + (q_peak − q0)/2``
    and ``E50 = (q50 − q0)/ε50``. Every point of the band weighs in (one crossing of q50 on
    a noisy curve does not), and the cubic follows the curvature of the rise, where a
    straight line through the band would misplace ε50 (by 8 % on a hyperbola). Falls back
    on the first crossing of q50 when the band holds fewer than 6 points.
    """
    q0 = float(q[0])
    dq = q_peak - q0
    if not dq > 0:
        return float("nan")
    up = q[: i_peak + 1] >= q0 + band[1] * dq
    stop = int(np.argmax(up)) if up.any() else i_peak
    sel = np.arange(stop + 1)
    sel = sel[(q[sel] >= q0 + band[0] * dq) & (q[sel] <= q0 + band[1] * dq)]
    q50 = q0 + 0.5 * dq
    if sel.size >= 6 and np.ptp(q[sel]) > 0:
        x = (q[sel] - q50) / dq
        c = np.polyfit(x, ea[sel], 3)
        e50 = float(c[-1])  # the cubic at x = 0, i.e. q = q50
        if e50 > 0:
            return (q50 - q0) / e50
    j = int(np.argmax(q >= q50))
    if j == 0:
        return float("nan")
    e_half = ea[j - 1] + (q50 - q[j - 1]) * (ea[j] - ea[j - 1]) / (q[j] - q[j - 1])
    return (q50 - q0) / e_half if e_half > 0 else float("nan")


def _figures(ea, ev, q, lat, s3, steps, wall) -> TriaxialResult:
    qs = smooth(ea, q)
    ip = int(np.argmax(qs))
    qp = float(qs[ip])
    s3p = float(smooth(ea, lat)[ip])  # the lateral stress actually held at the peak
    phi = math.degrees(math.asin(qp / (qp + 2 * s3p))) if qp > 0 else 0.0
    e50 = secant_e50(ea, q, qp, ip)
    j = int(np.argmax(qs >= 0.5 * qp))
    early = qs <= 0.25 * qp
    early[0] = True
    if np.count_nonzero(early) >= 3 and np.ptp(ea[early]) > 0:
        slope = np.polyfit(ea[early], ev[early], 1)[0]
    else:
        slope = ev[j] / ea[j] if j > 0 and ea[j] > 0 else float("nan")
    nu = 0.5 * (1.0 - slope)
    late = ea >= ea[ip] + 0.5 * (ea[-1] - ea[ip])
    psi = float("nan")
    if np.count_nonzero(late) >= 3:
        d = np.polyfit(ea[late], ev[late], 1)[0]
        sinpsi = -d / (2.0 - d)
        psi = math.degrees(math.asin(max(-1.0, min(1.0, sinpsi))))
    return TriaxialResult(ea, ev, q, lat, s3, qp, phi, float(e50), float(nu), psi, steps, wall)


def mohr_coulomb_curve(axial_strain: np.ndarray, young: float, poisson: float,
                       friction: float, dilatancy: float, confinement: float,
                       cohesion: float = 0.0):
    """Drained triaxial response of elastic–perfectly plastic Mohr–Coulomb (σ3 constant).

    ``q = E ε_a`` up to ``q_f = σ3 (K_p − 1) + 2c√K_p``, ``K_p = (1 + sin φ)/(1 − sin φ)``;
    ``ε_v = (1 − 2ν) ε_a`` elastically, then ``dε_v/dε_a = 1 − N_ψ``,
    ``N_ψ = (1 + sin ψ)/(1 − sin ψ)`` (compression positive).

    Returns
    -------
    q : Pa; eps_v : -   (arrays like ``axial_strain``)
    """
    kp = (1 + math.sin(math.radians(friction))) / (1 - math.sin(math.radians(friction)))
    npsi = (1 + math.sin(math.radians(dilatancy))) / (1 - math.sin(math.radians(dilatancy)))
    qf = confinement * (kp - 1) + 2 * cohesion * math.sqrt(kp)
    ey = qf / young
    ea = np.asarray(axial_strain, float)
    q = np.minimum(young * ea, qf)
    ev = np.where(ea <= ey, (1 - 2 * poisson) * ea,
                  (1 - 2 * poisson) * ey + (1 - npsi) * (ea - ey))
    return q, ev
