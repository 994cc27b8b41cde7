"""The registry of verification cases behind ``geosim verify``.

A case runs one geosim computation at one resolution and returns the measured value, its
closed-form or published reference, the relative error, the steps and the wall time, plus
the inputs needed to recompute the reference. Each case names the tolerance of the issue
that defined it, applied at its ``target`` resolution.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Case:
    """One verification case.

    Attributes
    ----------
    name : str
        Short identifier, e.g. ``fem_beam``.
    reference : str
        The reference solution and its source, in words.
    run : callable(resolution) -> dict
        Returns at least ``value``, ``reference``, ``error`` (relative), ``steps``, ``wall``
        and ``inputs``; may add ``elements``.
    quick, full : list
        Resolutions run by ``geosim verify --quick`` and by the full run.
    target : Any
        The resolution at which ``tolerance`` must hold.
    tolerance : float
        Bound on |relative error| at ``target``.
    """

    name: str
    reference: str
    run: Callable[[Any], dict]
    quick: list
    full: list
    target: Any
    tolerance: float
    tags: tuple[str, ...] = field(default_factory=tuple)


REGISTRY: dict[str, Case] = {}


def register(case: Case) -> Case:
    if case.name in REGISTRY:
        raise ValueError(f"verification case {case.name!r} registered twice")
    REGISTRY[case.name] = case
    return case


# ------------------------------------------------------------------ finite elements


def _fem_beam(n):
    from geosim.fem.cases import BEAM, run_beam

    out = run_beam(tuple(n))
    out["inputs"] = {**BEAM, "mesh": list(n), "supports": "both end faces fully fixed",
                     "load": "pressure q/b on the top face"}
    return out


register(Case(
    name="fem_beam",
    reference="clamped-clamped Timoshenko beam, q L^4/(384 E I) + q L^2/(8 kappa G A), "
              "kappa = 10(1+nu)/(12+11nu) (Cowper 1966)",
    run=_fem_beam,
    quick=[(10, 2, 2), (20, 4, 4)],
    full=[(10, 2, 2), (20, 4, 4), (40, 8, 8)],
    target=(20, 4, 4),
    tolerance=0.01,
    tags=("fem", "hex8"),
))


def _fem_triaxial(psi):
    from geosim.fem.cases import run_triaxial

    out = run_triaxial(psi=psi)
    out["inputs"] = {"sigma3": 100e3, "phi": 30.0, "psi": psi, "c": 0.0, "E": 150e6,
                     "nu": 0.28, "formula": "q = sigma3 (Kp - 1) + 2 c sqrt(Kp)"}
    return out


register(Case(
    name="fem_mohr_coulomb_triaxial",
    reference="drained triaxial peak q = 2 sin(phi) sigma3 / (1 - sin(phi)) (Mohr-Coulomb)",
    run=_fem_triaxial,
    quick=[0.0, 30.0],
    full=[0.0, 30.0],
    target=None,  # every resolution (both dilatancy angles) must meet the tolerance
    tolerance=0.005,
    tags=("fem", "material"),
))


# ------------------------------------------------------------------ tunnel


def _wished_in_place(res):
    from geosim.verify.tunnel import wished_in_place

    near, t = res
    return wished_in_place(near=near, thickness=t)


register(Case(
    name="tunnel_wished_in_place",
    reference="thin ring bonded to elastic ground under in-situ stress (Einstein & Schwartz "
              "1979 problem, no slip; derived in geosim.verify.references.lined_tunnel): "
              "thrust and moment at the crown and spring line",
    run=_wished_in_place,
    quick=[(0.4, 0.1), (0.4, 0.2), (0.4, 0.4)],
    full=[(0.8, 0.2), (0.4, 0.2), (0.2, 0.2), (0.1, 0.2), (0.2, 0.1), (0.2, 0.4)],
    target=None,
    tolerance=0.05,
    tags=("fem", "shell", "tunnel"),
))


# ------------------------------------------------------------------ coupled (paper sect. 4)


def _sphere_on(kind: str, damping: float) -> dict:
    import time

    from geosim.fem.cases import navier_plate_centre, timoshenko_clamped_udl
    from geosim.scene.load import load_scene
    from geosim.stages.structures import (
        build_structure,
        centre_deflection,
        navier_plate_point_centre,
        timoshenko_clamped_point,
    )

    scene = load_scene(f"{kind}_sphere")
    run = build_structure(scene, damping=damping)
    t0 = time.perf_counter()
    run.result = run.loop.run(scene.solver.force_tolerance, scene.solver.energy_tolerance, 40_000)
    wall = time.perf_counter() - t0
    w = centre_deflection(run)
    load = scene.stages[0].pressure
    if kind == "beam":
        b = scene.beam
        m = scene.materials[b.material]
        ref = (timoshenko_clamped_udl(b.length, b.width, b.height, m.young, m.poisson, load * b.width)
               + timoshenko_clamped_point(b.length, b.width, b.height, m.young, m.poisson,
                                          scene.sphere.weight))
        inputs = {"L": b.length, "b": b.width, "h": b.height, "mesh": list(b.elements)}
    else:
        p = scene.plate
        m = scene.materials[p.material]
        ref = (navier_plate_centre(p.size[0], p.thickness, m.young, m.poisson, load)
               + navier_plate_point_centre(p.size[0], p.thickness, m.young, m.poisson,
                                           scene.sphere.weight))
        inputs = {"a": p.size[0], "t": p.thickness, "mesh": list(p.elements)}
    inputs.update(E=m.young, nu=m.poisson, pressure=load, sphere_weight=scene.sphere.weight,
                  cundall_damping=damping)
    return {"value": w, "reference": ref, "error": w / ref - 1.0, "steps": run.result.steps,
            "wall": wall, "inputs": inputs, "converged": run.result.converged}


register(Case(
    name="coupled_sphere_on_beam",
    reference="midspan deflection: clamped Timoshenko beam, uniform load + midspan point "
              "load (the sphere's weight) after the sphere rolls to midspan (paper sect. 4.1)",
    run=lambda c: _sphere_on("beam", c),
    quick=[0.3],
    full=[0.1, 0.3, 0.6],
    target=None,
    tolerance=0.01,
    tags=("coupled",),
))

register(Case(
    name="coupled_sphere_on_plate",
    reference="centre deflection: Navier series, uniform + central point load (paper sect. 4.2)",
    run=lambda c: _sphere_on("plate", c),
    quick=[0.3],
    full=[0.1, 0.3, 0.6],
    target=None,
    tolerance=0.005,
    tags=("coupled",),
))


def passes(case: Case, resolution, error: float) -> bool | None:
    """Whether a record meets the case's tolerance (None where no tolerance applies)."""
    applies = case.target is None or _same(resolution, case.target)
    if not applies:
        return None
    return bool(math.isfinite(error) and abs(error) <= case.tolerance)


def _same(a, b) -> bool:
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return list(a) == list(b)
    return a == b
