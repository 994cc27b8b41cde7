"""Paper section 4.2: a sphere on a simply supported square plate under uniform load.

Scene ``workflows/plate_sphere.toml`` (a = 10 m, t = 0.2 m, 10 x 10 Belytschko-Tsay shells
split into four facets each, Table I, 1.5 kPa, the 0.1 m sphere with a fictitious 9,810 N
weight starting off-centre). Reference: Navier's series for the uniform load (with the
Mindlin shear correction, ``geosim.fem.cases.navier_plate_centre``) plus the Kirchhoff
series for a central point load.
"""

from __future__ import annotations

import numpy as np
import pytest

from geosim.fem.cases import navier_plate_centre
from geosim.scene.load import load_scene
from geosim.stages.structures import (
    build_structure,
    centre_deflection,
    equivalent_fe,
    navier_plate_point_centre,
)

DAMPINGS = (0.1, 0.3, 0.6)


@pytest.fixture(scope="module")
def scene():
    return load_scene("plate_sphere")


@pytest.fixture(scope="module")
def runs(scene):
    out = {}
    for c in DAMPINGS:
        run = build_structure(scene, damping=c)
        run.result = run.loop.run(scene.solver.force_tolerance, scene.solver.energy_tolerance,
                                  40_000)
        out[c] = run
    return out


def test_point_series_against_the_tabulated_coefficient():
    D = 1.0 / (12 * (1 - 0.3**2))  # E = 1, t = 1
    w = navier_plate_point_centre(1.0, 1.0, 1.0, 0.3, 1.0)
    assert w * D == pytest.approx(0.01160, abs=5e-6)


def test_sphere_reaches_the_centre(scene, runs):
    a = scene.plate.size[0]
    for c, run in runs.items():
        assert run.result.converged, f"damping {c}: {run.result}"
        xy = run.loop.de.state.pos[0, :2]
        assert np.abs(xy - a / 2).max() < 0.01 * a, f"damping {c}: sphere at {xy}"


def test_centre_deflection_within_half_a_percent_of_navier(scene, runs):
    p = scene.plate
    mat = scene.materials[p.material]
    ref = (navier_plate_centre(p.size[0], p.thickness, mat.young, mat.poisson,
                               scene.stages[0].pressure)
           + navier_plate_point_centre(p.size[0], p.thickness, mat.young, mat.poisson,
                                       scene.sphere.weight))
    fe_alone = centre_deflection(equivalent_fe(scene, np.array([5.0, 5.0, 0.0])))
    for c, run in runs.items():
        w = centre_deflection(run)
        assert w == pytest.approx(ref, rel=5e-3), f"damping {c}: {w:.5f} vs {ref:.5f} m"
        assert w == pytest.approx(fe_alone, rel=1e-3), f"damping {c}"


def test_deflection_does_not_depend_on_damping(runs):
    w = np.array([centre_deflection(r) for r in runs.values()])
    assert np.ptp(w) / w.mean() < 1e-3
