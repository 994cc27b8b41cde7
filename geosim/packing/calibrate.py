"""Calibration of the DE micro-parameters against a Mohr–Coulomb soil (Belheine et al. 2009).

The search uses the scaling of each macro figure with one micro-parameter, one at a time:

* ``E50 ∝ k_n`` at fixed structure and α (linear contacts): ``k_n ← k_n·E_target/E50``;
* the peak friction angle rises with the contact friction μ and the rolling coefficient η:
  secant steps on μ (then on η once μ reaches its cap) towards φ_target;
* ν falls as α = k_s/k_n rises: ``α ← α·(ν50/ν_target)^2`` clipped to (0, 1].

Each iteration is one triaxial test; the loop stops when φ is within ``phi_tol`` degrees and
E50 within ``e_tol`` relative, or after ``max_iter`` tests. Every test is returned.
"""

from __future__ import annotations

import logging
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


def calibrate(sample: Sample, target, confinement: float, axial_strain: float = 0.05,
              strain_rate: float = 0.5, max_iter: int = 6, phi_tol: float = 2.0,
              e_tol: float = 0.10, tune_alpha: bool = False) -> tuple[Calibration, int]:
    """Search k_n, μ, (η, β, α) so the sample's triaxial response matches ``target``.

    Parameters
    ----------
    sample : Sample
    target : MohrCoulombMaterial-like
        ``young`` (Pa), ``poisson``, ``friction`` and ``dilatancy`` (degrees).
    confinement : float, Pa
    Returns
    -------
    (Calibration, int)
        All tests and the index of the best.
    """
    s = sample.spec
    micro = dict(kn=s.kn, ks_kn=s.ks_kn, friction=s.friction,
                 rolling_stiffness=s.rolling_stiffness, rolling_plastic=s.rolling_plastic)
    cal = Calibration()
    prev = None
    for it in range(max_iter):
        r = run_triaxial(sample, confinement, axial_strain, strain_rate, micro=micro,
                         record_every=25)
        cal.micro.append(dict(micro))
        cal.results.append(r)
        log.info("calibrate %d: %s -> phi %.2f E50 %.4g nu %.3f", it, micro, r.phi_peak,
                 r.e50, r.poisson)
        ok_phi = abs(r.phi_peak - target.friction) <= phi_tol
        ok_e = abs(r.e50 / target.young - 1.0) <= e_tol
        if ok_phi and ok_e:
            cal.converged = True
            break
        new = dict(micro)
        if not ok_e and np.isfinite(r.e50) and r.e50 > 0:
            new["kn"] = micro["kn"] * target.young / r.e50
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
        prev = (micro, r.phi_peak)
        micro = new
    scores = [_score(r_, target.friction, target.young) for r_ in cal.results]
    return cal, int(np.argmin(scores))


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
    a1.set_ylabel("deviator stress q = σ1 − σ3 (kPa)")
    a1.legend()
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
