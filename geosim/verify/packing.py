"""The DE packing's triaxial test against the Mohr-Coulomb soil it is calibrated to.

``workflows/triaxial.toml`` (issue #6): a DE sample between six servo-controlled walls,
100 kPa confinement, strain-controlled axial compression; its peak deviator is compared
with the drained Mohr-Coulomb peak of the scene's target soil (E, nu, phi, psi, c).
The scene's micro-parameters (Table III) are used as they are; the calibration search of
``geosim calibrate`` is not run here (docs/packing.md: it did not converge in E50).
"""

from __future__ import annotations

#: Porosity of every verify sample: the scene's 0.40 is out of reach below ~2,000 spheres
#: (frictionless compaction jams at 0.430 for 500, 0.415 for 1,000); 0.43 is the porosity
#: of docs/packing.md's 500-sphere measurements.
POROSITY = 0.43
#: Axial strain and strain rate of the verify run (the scene's are 0.1 and 0.05 /s: the
#: peak is reached by 5 %; 0.5 /s is the rate of docs/packing.md's measurements).
AXIAL_STRAIN = 0.05
STRAIN_RATE = 0.5


def triaxial_reference(inputs: dict) -> float:
    """Drained Mohr-Coulomb peak deviator q = sigma3 (K_p - 1) + 2 c sqrt(K_p), Pa."""
    from geosim.fem.cases import mc_triaxial_peak

    t = inputs["target"]
    return mc_triaxial_peak(inputs["confinement"], t["cohesion"], t["friction"])


def packing_triaxial(n_spheres: int) -> dict:
    """Sample of ``n_spheres`` at :data:`POROSITY` (the scene's otherwise) compacted to 100 kPa, then
    :func:`geosim.packing.triaxial.run_triaxial`; the peak deviator against the target's."""
    import time

    from geosim.packing.commands import triaxial_sample_spec
    from geosim.packing.sample import make_sample
    from geosim.packing.triaxial import run_triaxial
    from geosim.scene.load import load_scene

    sc = load_scene("triaxial", [f"sample.n_spheres={n_spheres}", f"sample.porosity={POROSITY}"])
    spec, stage, target = triaxial_sample_spec(sc)
    smp, pp, mean_r = sc.sample, sc.sample.particles, spec.radius_mean
    t0 = time.perf_counter()
    sample = make_sample(spec)
    t_sample = time.perf_counter() - t0
    r = run_triaxial(sample, stage.confinement, axial_strain=AXIAL_STRAIN,
                     strain_rate=STRAIN_RATE, record_every=25)
    wall = time.perf_counter() - t0
    inputs = {
        "confinement": stage.confinement,
        "target": {"young": target.young, "poisson": target.poisson,
                   "friction": target.friction, "dilatancy": target.dilatancy,
                   "cohesion": target.cohesion},
        "sample": {"n_spheres": sample.n, "size": smp.size, "radius_mean": mean_r,
                   "radius_spread": smp.radius_spread, "porosity_target": smp.porosity,
                   "porosity": sample.porosity, "coordination": sample.coordination,
                   "seed": smp.seed},
        "micro": {"kn": pp.kn, "ks_kn": pp.ks_kn, "friction": pp.friction,
                  "rolling_stiffness": pp.rolling_stiffness,
                  "rolling_plastic": pp.rolling_plastic, "density": pp.density,
                  "damping": pp.damping},
        "axial_strain": AXIAL_STRAIN, "strain_rate": STRAIN_RATE,
        "phi_peak": r.phi_peak, "e50": r.e50, "sample_time_s": t_sample,
        "formula": "q = sigma3 (Kp - 1) + 2 c sqrt(Kp), Kp = (1 + sin phi)/(1 - sin phi)",
    }
    ref = triaxial_reference(inputs)
    return {"value": r.q_peak, "reference": ref, "error": r.q_peak / ref - 1.0,
            "steps": r.steps, "wall": wall, "elements": sample.n, "inputs": inputs,
            "quantity": "peak deviator (Pa); phi_peak in the inputs"}


def deviator_tolerance(phi: float = 30.0, dphi: float = 2.0) -> float:
    """Relative change of the Mohr-Coulomb peak deviator when phi drops by ``dphi``: the
    issue #6 bound (phi_peak within 2 deg of 30) on the tighter side, in deviator terms."""
    from geosim.fem.cases import mc_triaxial_peak

    return 1.0 - mc_triaxial_peak(1.0, 0.0, phi - dphi) / mc_triaxial_peak(1.0, 0.0, phi)
