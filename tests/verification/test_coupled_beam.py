"""Paper section 4.1: a sphere rolls to midspan on a clamped beam under uniform pressure.

Scene ``workflows/beam_sphere.toml`` (L = 10 m, b = h = 0.5 m, 20 x 4 x 4 one-point hex8,
Table I, 1 kPa, a 0.1 m sphere with a fictitious 9,810 N weight starting 2 m from
midspan). References: the Timoshenko beam (Cowper's kappa) for uniform plus midspan point
load, and the FE beam alone under the same pressure plus the weight as a nodal load, which
carries the mesh's own 2.9 % stiffness (docs/validation_fem.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from geosim.fem.cases import timoshenko_clamped_udl
from geosim.scene.load import load_scene
from geosim.stages.structures import (
    build_structure,
    centre_deflection,
    equivalent_fe,
    timoshenko_clamped_point,
)

DAMPINGS = (0.1, 0.3, 0.6)


@pytest.fixture(scope="module")
def scene():
    return load_scene("beam_sphere")


@pytest.fixture(scope="module")
def runs(scene):
    out = {}
    for c in DAMPINGS:
        run = build_structure(scene, damping=c)
        run.result = run.loop.run(scene.solver.force_tolerance, scene.solver.energy_tolerance,
                                  40_000)
        out[c] = run
    return out


def test_point_load_closed_form_against_hand_values():
    # bending 9810*10^3/(192*30e6*0.5^4/12) = 0.327000 m; shear with kappa = 12.5/14.75
    w = timoshenko_clamped_point(10.0, 0.5, 0.5, 30e6, 0.25, 9810.0)
    kappa = 10 * 1.25 / (12 + 11 * 0.25)
    assert w == pytest.approx(9810e3 / (192 * 30e6 * 0.5**4 / 12)
                              + 9810 * 10 / (4 * kappa * 12e6 * 0.25), rel=1e-14)
    assert 9810e3 / (192 * 30e6 * 0.5**4 / 12) == pytest.approx(0.327, rel=1e-12)


def test_sphere_rolls_to_midspan_for_every_damping(scene, runs):
    L = scene.beam.length
    for c, run in runs.items():
        assert run.result.converged, f"damping {c}: {run.result}"
        x = run.loop.de.state.pos[0, 0]
        assert abs(x - L / 2) < 0.01 * L, f"damping {c}: sphere at x = {x:.4f} m"


def test_deflection_matches_fe_alone_and_closed_form(scene, runs):
    b = scene.beam
    mat = scene.materials[b.material]
    q = scene.stages[0].pressure * b.width
    ref = (timoshenko_clamped_udl(b.length, b.width, b.height, mat.young, mat.poisson, q)
           + timoshenko_clamped_point(b.length, b.width, b.height, mat.young, mat.poisson,
                                      scene.sphere.weight))
    fe_alone = centre_deflection(equivalent_fe(scene, np.array([b.length / 2, 0.0, 0.0])))
    for c, run in runs.items():
        w = centre_deflection(run)
        # same discrete problem: the coupled loop adds only its equilibrium tolerance
        assert w == pytest.approx(fe_alone, rel=2e-3), f"damping {c}"
        # the 20x4x4 one-point beam is 2.9 % stiff under uniform load (validation_fem.md)
        assert -0.04 < w / ref - 1.0 < 0.0, f"damping {c}: {w:.5f} vs {ref:.5f} m"


def test_deflection_does_not_depend_on_damping(runs):
    w = np.array([centre_deflection(r) for r in runs.values()])
    assert np.ptp(w) / w.mean() < 1e-3


def test_more_damping_reaches_equilibrium_sooner(runs):
    steps = [runs[c].result.steps for c in DAMPINGS]
    assert steps[-1] < steps[0], steps
