"""Calibration of the DE micro-parameters against a Mohr–Coulomb soil (Belheine et al. 2009).

The search uses the scaling of each macro figure with one micro-parameter, one at a time:

* ``E50 ∝ k_n`` at fixed structure and α (linear contacts): ``k_n ← k_n·E_target/E50``.
  This holds because every test first brings the sample back to σ3 isotropically with the
  new k_n (:func:`~geosim.packing.triaxial.run_triaxial`); without that stage a sample
  compacted at another k_n starts at σ3·k_n/k_n0 on its axial walls, and E50 read from the
  offset curve is not monotonic in k_n;
* the peak friction angle rises with the contact friction μ and the rolling coefficient η:
  secant steps on μ (then on η once μ reaches its cap) towards φ_target;
* ν falls as α = k_s/k_n rises: ``α ← α·(ν50/ν_target)^2`` clipped to (0, 1].

Each iteration is one triaxial test; the loop stops when φ is within ``aim·phi_tol`` degrees
and E50 within ``aim·e_tol`` relative (half the targets by default), or after ``max_iter``
tests. Every test is returned; the calibration has converged when its best test meets the
targets themselves.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from geosim.packing.sample import Sample
from geosim.packing.triaxial import TriaxialResult, mohr_coulomb_curve, run_triaxial

log = logging.getLogger(__name__)


@dataclass
class Calibration:
    """Micro-parameters tried, their triaxial results, and the best one."""

    micro: list[dict] = field(default_factory=list)
    results: list[TriaxialResult] = field(default_factory=list)
    converged: bool = False

    @property
    def best(self) -> int:
        return int(np.argmin([r_.__dict__.get("_score", 0.0) for r_ in self.results]))


def _score(r: TriaxialResult, phi_t: float, e_t: float) -> float:
    return abs(r.phi_peak - phi_t) / 2.0 + abs(r.e50 / e_t - 1.0) / 0.1


def calibrate(sample: Sample, target, confinement: float, axial_strain: float = 0.04,
              strain_rate: float = 0.05, max_iter: int = 6, phi_tol: float = 2.0,
              e_tol: float = 0.10, tune_alpha: bool = False, aim: float = 0.5
              ) -> tuple[Calibration, int]:
    """Search k_n, μ, (η, β, α) so the sample's triaxial response matches ``target``.

    Parameters
    ----------
    sample : Sample
    target : MohrCoulombMaterial-like
        ``young`` (Pa), ``poisson``, ``friction`` and ``dilatancy`` (degrees).
    confinement : float, Pa
    axial_strain, strain_rate : float
        Of each test (:func:`~geosim.packing.triaxial.run_triaxial`).
    max_iter : int
        Tests at most.
    phi_tol, e_tol : float
        The targets: φ_peak within ``phi_tol`` degrees, E50 within ``e_tol`` (relative).
        ``converged`` means the best test meets both.
    aim : float
        The search goes on until a test is within ``aim`` times both tolerances, so that
        the result is not on the edge of the targets (another seed of the same sample
        scatters by a few per cent in E50).
    tune_alpha : bool
        Also move α = k_s/k_n towards the target ν.

    Returns
    -------
    (Calibration, int)
        All tests and the index of the best.

    Notes
    -----
    k_n step: ``E50 ∝ k_n^b``; b = 1 for the first step, then the exponent measured between
    the last two tests of different k_n (clipped to [0.3, 1]): E50 grows less than k_n
    because part of the strain at half the peak is sliding, which k_n does not stiffen.
    """
    s = sample.spec
    micro = dict(kn=s.kn, ks_kn=s.ks_kn, friction=s.friction,
                 rolling_stiffness=s.rolling_stiffness, rolling_plastic=s.rolling_plastic)
    cal = Calibration()
    prev = None
    for it in range(max_iter):
        r = run_triaxial(sample, confinement, axial_strain, strain_rate, micro=micro)
        cal.micro.append(dict(micro))
        cal.results.append(r)
        log.info("calibrate %d: %s -> phi %.2f E50 %.4g nu %.3f", it, micro, r.phi_peak,
                 r.e50, r.poisson)
        ok_phi = abs(r.phi_peak - target.friction) <= aim * phi_tol
        ok_e = abs(r.e50 / target.young - 1.0) <= aim * e_tol
        if ok_phi and ok_e:
            break
        new = dict(micro)
        if not ok_e and np.isfinite(r.e50) and r.e50 > 0:
            expo = 1.0
            if prev is not None and prev[0]["kn"] != micro["kn"] and prev[2] > 0:
                expo = math.log(r.e50 / prev[2]) / math.log(micro["kn"] / prev[0]["kn"])
                expo = float(np.clip(expo, 0.3, 1.0))
            new["kn"] = micro["kn"] * (target.young / r.e50) ** (1.0 / expo)
        if not ok_phi:
            dphi = target.friction - r.phi_peak
            if prev is not None and abs(r.phi_peak - prev[1]) > 0.2 and \
                    prev[0]["friction"] != micro["friction"]:
                slope = (r.phi_peak - prev[1]) / (micro["friction"] - prev[0]["friction"])
                step = dphi / slope if slope > 0 else 2.0 * dphi
            else:
                step = 2.0 * dphi
            mu = micro["friction"] + float(np.clip(step, -15.0, 15.0))
            if mu > 60.0:  # friction alone is not enough: add rolling resistance
                new["rolling_stiffness"] = max(micro["rolling_stiffness"], 1.0)
                new["rolling_plastic"] = micro["rolling_plastic"] + 0.1
                mu = 60.0
            new["friction"] = float(np.clip(mu, 5.0, 60.0))
        if tune_alpha and np.isfinite(r.poisson) and r.poisson > 0:
            new["ks_kn"] = float(np.clip(micro["ks_kn"] * (r.poisson / target.poisson) ** 2,
                                         1e-3, 1.0))
        prev = (micro, r.phi_peak, r.e50)
        micro = new
    scores = [_score(r_, target.friction, target.young) for r_ in cal.results]
    best = int(np.argmin(scores))
    rb = cal.results[best]
    cal.converged = bool(abs(rb.phi_peak - target.friction) <= phi_tol
                         and abs(rb.e50 / target.young - 1.0) <= e_tol)
    return cal, best


def plot_fit(result: TriaxialResult, target, path, title: str = "") -> None:
    """PNG of the DE curves (q and ε_v against ε_a) over the Mohr–Coulomb curves."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ea = result.axial_strain
    q_mc, ev_mc = mohr_coulomb_curve(ea, target.young, target.poisson, target.friction,
                                     target.dilatancy, result.confinement,
                                     getattr(target, "cohesion", 0.0))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 7), sharex=True)
    a1.plot(100 * ea, result.deviator / 1e3, label="DE packing")
    a1.plot(100 * ea, q_mc / 1e3, "--", label="Mohr–Coulomb (target)")
    if np.isfinite(result.e50) and result.e50 > 0:
        q0 = float(result.deviator[0])
        e_peak = (result.q_peak - q0) / result.e50
        a1.plot([0.0, 100 * e_peak], [q0 / 1e3, result.q_peak / 1e3], ":", color="k",
                lw=1, label=f"secant E50 = {result.e50 / 1e6:.0f} MPa")
    a1.axhline(result.q_peak / 1e3, color="0.6", lw=0.8)
    if np.isfinite(result.e50) and result.e50 > 0:
        # zoom on the first rise, where E50 is read
        e_zoom = 3.0 * 0.5 * (result.q_peak - float(result.deviator[0])) / result.e50
        z = ea <= e_zoom
        ins = a1.inset_axes([0.45, 0.12, 0.5, 0.4])
        ins.plot(100 * ea[z], result.deviator[z] / 1e3)
        ins.plot(100 * ea[z], q_mc[z] / 1e3, "--")
        ins.plot([0.0, 100 * e_peak], [q0 / 1e3, result.q_peak / 1e3], ":", color="k", lw=1)
        ins.set_xlim(0.0, 100 * e_zoom)
        ins.tick_params(labelsize=7)
        ins.set_title("first rise (ε_a %)", fontsize=7)
    a1.set_ylabel("deviator stress q = σ1 − σ3 (kPa)")
    a1.legend(loc="upper left", fontsize=8)
    a1.set_title(title or f"triaxial, σ3 = {result.confinement / 1e3:g} kPa: "
                 f"φ_peak {result.phi_peak:.1f}°, E50 {result.e50 / 1e6:.0f} MPa")
    a2.plot(100 * ea, 100 * result.volumetric_strain, label="DE packing")
    a2.plot(100 * ea, 100 * ev_mc, "--", label="Mohr–Coulomb (target)")
    a2.set_xlabel("axial strain (%)")
    a2.set_ylabel("volumetric strain (%, compression +)")
    a2.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
