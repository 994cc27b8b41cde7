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

from geosim.dem import DESolver, box_walls, make_state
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


def run_triaxial(sample: Sample, confinement: float, axial_strain: float = 0.1,
                 strain_rate: float = 0.05, micro: dict | None = None,
                 record_every: int = 100, damping: float | None = None) -> TriaxialResult:
    """Strain-controlled triaxial compression of ``sample`` at lateral stress σ3.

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
    lo, hi = _box(walls)
    size0 = hi - lo
    v0 = float(np.prod(size0))
    n_steps = int(math.ceil(axial_strain / (strain_rate * solver.dt)))
    lateral = [0, 1, 2, 3]
    k_w = np.zeros(walls.n)
    integ = np.zeros(walls.n)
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
        # servo of the lateral walls (move along the inward normal)
        fw = np.abs(np.einsum("ij,ij->i", walls.out_force, walls.normal))
        area = np.array([size[1] * size[2]] * 2 + [size[0] * size[2]] * 2)
        cap = 1e-3 * sample.radius.mean()
        for w in lateral:
            if k_w[w] > 0:
                err = (confinement * area[w] - fw[w]) / k_w[w]
                integ[w] = max(min(integ[w] + 0.02 * err, cap), -cap)
                dx = 0.5 * err + integ[w]
            else:
                dx = 0.1 * cap
            dx = max(min(dx, cap), -cap)
            walls.velocity[w] = walls.normal[w] * dx / solver.dt
        v_ax = 0.5 * strain_rate * size0[2]
        walls.velocity[4] = walls.normal[4] * v_ax
        walls.velocity[5] = walls.normal[5] * v_ax
        solver.advance()
    ea, ev, q, lat = (np.array(c) for c in zip(*rec, strict=True))
    return _figures(ea, ev, q, lat, confinement, n_steps + 1, time.perf_counter() - t0)


def _figures(ea, ev, q, lat, s3, steps, wall) -> TriaxialResult:
    ip = int(np.argmax(q))
    qp = float(q[ip])
    s3p = float(lat[ip])  # the lateral stress actually held at the peak
    phi = math.degrees(math.asin(qp / (qp + 2 * s3p))) if qp > 0 else 0.0
    # secant modulus at half the peak: first crossing of q = qp/2
    half = 0.5 * qp
    j = int(np.argmax(q >= half))
    if j == 0:
        e50 = float("nan")
    else:
        e_half = ea[j - 1] + (half - q[j - 1]) * (ea[j] - ea[j - 1]) / (q[j] - q[j - 1])
        e50 = half / e_half
    early = q <= 0.25 * qp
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
