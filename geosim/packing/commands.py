"""What ``geosim pack`` and ``geosim calibrate`` do, as plain functions returning a summary.

The CLI wraps these in thin click commands; everything is one call from Python too.
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path

import numpy as np

from geosim.errors import ConfigError
from geosim.packing.flip import Packing
from geosim.packing.io import cached, write_packing
from geosim.packing.relax import box_porosity, coordination, max_overlap
from geosim.packing.sample import SampleSpec, make_sample
from geosim.packing.zones import fill_region, region_of, zone_classes

log = logging.getLogger(__name__)

#: Spheres in the initial sample of each radius class.
DEFAULT_SAMPLE_SPHERES = 2000
#: Part of the packing cache key: raised when the packing algorithm changes what it builds
#: from the same parameters, so that packings cached by an earlier version are not reused.
#: 2: ``tile`` no longer adds a block past a box that whole blocks cover (b1e4f8d; the
#: built-in tunnel_quick zone had 1,058 extra spheres pressed in to 11 % overlap).
#: 3: samples are flipped with their seam spheres (:mod:`geosim.packing.seams`).
PACKING_VERSION = 3


def class_stress(scene, z: tuple[float, float]) -> float:
    """Isotropic stress of a class's sample: the mean geostatic stress at its mid-depth.

    ``p = ρ g |z_mid| (1 + 2 K0)/3`` with the domain soil's density and the first stage's
    K0 (1 without an initial stage); at least 10 kPa so shallow samples stay jammed.
    """
    soil = scene.materials[scene.domain.material]
    k0 = next((s.k0 for s in scene.stages if s.kind == "initial"), 1.0)
    zmid = 0.5 * (z[0] + z[1])
    return max(10e3, soil.density * scene.solver.gravity * abs(zmid) * (1 + 2 * k0) / 3)


def zone_parameters(scene, sample_spheres: int = DEFAULT_SAMPLE_SPHERES,
                    relax_steps: int = 400) -> dict:
    """Every parameter that determines a scene's packing (the cache key is their hash)."""
    zone = scene.de_zone
    region = region_of(scene)
    pp = zone.particles
    classes = zone_classes(scene)
    return {
        "region": {"type": type(region).__name__, **{k: getattr(region, k) for k in
                                                     region.__dataclass_fields__}},
        "classes": [
            {**SampleSpec(n_spheres=sample_spheres, radius_mean=c.radius_mean,
                          radius_spread=c.radius_spread, porosity=zone.porosity,
                          stress=class_stress(scene, c.z), kn=pp.kn, ks_kn=pp.ks_kn,
                          friction=pp.friction, rolling_stiffness=pp.rolling_stiffness,
                          rolling_plastic=pp.rolling_plastic, density=pp.density,
                          damping=pp.damping, seed=zone.seed + 7919 * k).as_attrs(),
             "name": c.name, "z": list(c.z), "align_z": c.align_z}
            for k, c in enumerate(classes)
        ],
        "relax_steps": relax_steps,
        "version": PACKING_VERSION,
    }


def build_zone(scene, sample_spheres: int = DEFAULT_SAMPLE_SPHERES,
               relax_steps: int = 400) -> Packing:
    """Generate, flip, trim and relax the DE zone of a tunnel scene (no cache)."""
    t0 = time.perf_counter()
    zone = scene.de_zone
    if zone is None or not zone.enabled:
        raise ConfigError("the scene has no enabled DE zone to pack", "de_zone.enabled",
                          None if zone is None else zone.enabled)
    params = zone_parameters(scene, sample_spheres, relax_steps)
    classes = zone_classes(scene)
    samples = []
    for c in params["classes"]:
        spec = SampleSpec(**{k: c[k] for k in SampleSpec.__dataclass_fields__})
        samples.append(make_sample(spec))
    t_sample = time.perf_counter() - t0
    pp = zone.particles
    relax_with = None if relax_steps <= 0 else dict(
        kn=pp.kn, ks_kn=pp.ks_kn, friction=pp.friction, density=pp.density,
        max_steps=relax_steps)
    pk = fill_region(region_of(scene), classes, samples, relax_with)
    t_flip = time.perf_counter() - t0 - t_sample
    pk.attrs.update({
        "sample_porosity": ",".join(f"{s.porosity:.5f}" for s in samples),
        "sample_coordination": ",".join(f"{s.coordination:.4f}" for s in samples),
        "sample_spheres": ",".join(str(s.n) for s in samples),
        "sample_edge": ",".join(f"{s.edge:.6g}" for s in samples),
        "time_sample_s": t_sample, "time_flip_relax_s": t_flip,
        "max_overlap": max_overlap(pk.position, pk.radius),
    })
    return pk


def _region_figures(scene, pk: Packing) -> tuple[float, float]:
    """Porosity and coordination of the zone (core volume excluded by the exact area)."""
    from geosim.geometry.layout import de_zone_volume

    vol = de_zone_volume(scene)
    solid = float(np.sum(4.0 / 3.0 * math.pi * pk.radius**3))
    return 1.0 - solid / vol, coordination(pk)


def pack_command(scene: str | Path | None, output: str | Path,
                 overrides: tuple[str, ...] = (), cache_dir: str | Path | None = None,
                 sample_spheres: int = DEFAULT_SAMPLE_SPHERES, relax_steps: int = 400) -> dict:
    """``geosim pack SCENE -o packing.nc``: build (or reuse) the scene's DE packing.

    Parameters
    ----------
    scene : path or None
        Scene file (None: the built-in default scene).
    output : path
        Packing file to write (netCDF, see :mod:`geosim.packing.io`).
    overrides : tuple of "path=value"
    cache_dir : path, optional
        Cache folder; default :func:`geosim.packing.io.default_cache_dir`.
    sample_spheres, relax_steps : int

    Returns
    -------
    dict
        ``n_spheres``, ``porosity``, ``coordination``, ``time_s``, ``cache_hit``,
        ``output``, ``per_class`` (name, spheres, sample porosity).
    """
    from geosim.scene.load import load_scene

    t0 = time.perf_counter()
    sc = load_scene(scene, tuple(overrides))
    if sc.kind != "tunnel":
        raise ConfigError("must be a tunnel scene with a de_zone to pack", "kind", sc.kind)
    output = Path(output)
    if cache_dir is None:
        from geosim.packing.io import default_cache_dir

        cache_dir = default_cache_dir()
    cache_dir = Path(cache_dir)
    params = zone_parameters(sc, sample_spheres, relax_steps)
    pk, _, hit = cached(params, lambda: build_zone(sc, sample_spheres, relax_steps),
                        cache_dir)
    por, z = _region_figures(sc, pk)
    pk.attrs.update({"porosity": por, "coordination": z, "scene": sc.name})
    write_packing(output, pk, params)
    names = [c["name"] for c in params["classes"]]
    summary = {
        "n_spheres": pk.n, "porosity": por, "coordination": z,
        "time_s": time.perf_counter() - t0, "cache_hit": hit, "output": str(output),
        "per_class": [{"name": nm, "spheres": int(np.count_nonzero(pk.subzone == k))}
                      for k, nm in enumerate(names)],
    }
    log.info("pack: %s", summary)
    return summary


def triaxial_sample_spec(sc):
    """The sample, triaxial stage and target material of a triaxial scene.

    The mean radius is the one that fills the scene's cube with its ``n_spheres`` at its
    porosity (radii uniform within the spread). Returns ``(SampleSpec, stage, material)``.
    """
    smp, pp = sc.sample, sc.sample.particles
    stage = next(s for s in sc.stages if s.kind == "triaxial")
    target = sc.materials[sc.target]
    mean_r = ((1 - smp.porosity) * smp.size**3 / (smp.n_spheres * 4 / 3 * math.pi
                                                   * (1 + smp.radius_spread**2))) ** (1 / 3)
    spec = SampleSpec(n_spheres=smp.n_spheres, radius_mean=mean_r,
                      radius_spread=smp.radius_spread, porosity=smp.porosity,
                      stress=stage.confinement, kn=pp.kn, ks_kn=pp.ks_kn, friction=pp.friction,
                      rolling_stiffness=pp.rolling_stiffness,
                      rolling_plastic=pp.rolling_plastic, density=pp.density,
                      damping=pp.damping, seed=smp.seed)
    return spec, stage, target


def calibrate_command(scene: str | Path | None, output_dir: str | Path,
                      overrides: tuple[str, ...] = (), max_iter: int = 6,
                      axial_strain: float | None = None, strain_rate: float | None = None
                      ) -> dict:
    """``geosim calibrate SCENE -o DIR``: triaxial tests and the micro-parameter search.

    Writes ``DIR/triaxial_fit.png`` (best DE curve over the Mohr–Coulomb target) and
    returns a summary: ``n_spheres``, ``porosity``, ``coordination``, ``seed`` and
    ``sample_kn`` (the sample, compacted with the starting k_n; every test first brings it
    back to σ3 with its own k_n), ``confinement``, ``axial_strain``, ``strain_rate``,
    ``time_s``,
    ``best`` (micro-parameters), ``phi_peak``, ``e50``, ``poisson``, ``target`` figures,
    ``converged``, ``tests`` (one dict per triaxial run), ``plot``.
    """
    from geosim.packing.calibrate import calibrate, plot_fit
    from geosim.scene.load import load_scene

    t0 = time.perf_counter()
    sc = load_scene(scene, tuple(overrides))
    if sc.kind != "triaxial":
        raise ConfigError("must be a triaxial scene to calibrate", "kind", sc.kind)
    spec, stage, target = triaxial_sample_spec(sc)
    sample = make_sample(spec)
    axial_strain = axial_strain or stage.axial_strain
    strain_rate = strain_rate or stage.strain_rate
    cal, best = calibrate(sample, target, stage.confinement, axial_strain=axial_strain,
                          strain_rate=strain_rate, max_iter=max_iter)
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    r = cal.results[best]
    plot = out / "triaxial_fit.png"
    plot_fit(r, target, plot)
    summary = {
        "n_spheres": sample.n, "porosity": sample.porosity,
        "coordination": sample.coordination, "seed": spec.seed,
        "sample_kn": spec.kn, "confinement": stage.confinement,
        "axial_strain": axial_strain, "strain_rate": strain_rate,
        "time_s": time.perf_counter() - t0,
        "best": cal.micro[best], "phi_peak": r.phi_peak, "e50": r.e50,
        "poisson": r.poisson, "dilatancy": r.dilatancy, "converged": cal.converged,
        "target": {"young": target.young, "poisson": target.poisson,
                   "friction": target.friction, "dilatancy": target.dilatancy},
        "tests": [{**m, "phi_peak": t.phi_peak, "e50": t.e50, "poisson": t.poisson}
                  for m, t in zip(cal.micro, cal.results, strict=True)],
        "plot": str(plot),
    }
    log.info("calibrate: %s", summary)
    return summary


__all__ = ["box_porosity", "build_zone", "calibrate_command", "pack_command",
           "triaxial_sample_spec", "zone_parameters"]
