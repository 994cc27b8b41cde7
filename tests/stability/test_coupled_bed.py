"""A dense bed of 2,420 spheres settled on a simply supported shell plate: the force the
facets pass to the plate's nodes equals the bed's weight (the side walls are frictionless,
so they carry none of it)."""

from __future__ import annotations

import numpy as np
import pytest

from geosim.dem.solver import DESolver
from geosim.dem.state import make_materials, make_state
from geosim.dem.walls import Walls
from geosim.fem.bc import BoundaryConditions
from geosim.fem.materials import Material
from geosim.fem.model import build_model, new_state
from geosim.interface import Interface, facets_from_mesh
from geosim.mesh.structured import rect_quad4
from geosim.solver.loop import CoupledLoop, FEPart

A = 2.0          # plate edge, m
R = 0.04         # mean radius, m
NX, NZ = 22, 5   # spheres per row, layers


def bed_on_plate(n_el: int = 8, seed: int = 3) -> CoupledLoop:
    """Bed of NX x NX x NZ spheres on an n_el x n_el shell plate inside frictionless walls."""
    mesh = rect_quad4((n_el, n_el), (A, A))
    model = build_model(mesh, [Material(E=150e6, nu=0.2, rho=2600.0)], shell_thickness=0.2)
    bc = BoundaryConditions.empty(model).fix("boundary", "z")
    x = mesh.nodes
    bc = bc.fix(np.flatnonzero(np.linalg.norm(x[:, :2], axis=1) < 1e-9), "xy")
    bc = bc.fix(np.flatnonzero(np.linalg.norm(x[:, :2] - [A, 0], axis=1) < 1e-9), "y")
    fe = FEPart(model, new_state(model), bc)
    rng = np.random.default_rng(seed)
    h = A / NX
    g = (np.arange(NX) + 0.5) * h
    gx, gy, gz = np.meshgrid(g, g, R * 1.1 + np.arange(NZ) * h, indexing="ij")
    pos = np.column_stack([gx.ravel(), gy.ravel(), gz.ravel()])
    pos[:, :2] += rng.uniform(-0.02, 0.02, (len(pos), 2)) * h
    radius = R * rng.uniform(0.9, 1.0, len(pos))
    mats = make_materials(young=[2e7, 2e7, 2e7], stiffness_ratio=[0.4, 0.4, 0.4],
                          friction_deg=[30.0, 30.0, 0.0], density=[2600.0] * 3,
                          damping=[0.3, 0.3, 0.3])
    state = make_state(pos, radius, mats, material=0)
    pts = np.array([[0, 0, 0], [A, 0, 0], [0, 0, 0], [0, A, 0]], float)
    nrm = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]], float)
    walls = Walls(pts, nrm, np.zeros(3), 2)
    de = DESolver(state, mats, walls=walls, skin=0.2 * R)
    facets = facets_from_mesh(mesh, shell_sets=(next(iter(mesh.shell_sets)),), material=1)
    itf = Interface(facets, skin=0.2 * R)
    return CoupledLoop(fe=fe, de=de, interface=itf, facet_material=1)


@pytest.fixture(scope="module")
def settled():
    loop = bed_on_plate()
    res = loop.run(2e-3, 1e-4, 16_000, check_every=100)
    return loop, res


def test_force_on_the_plate_equals_the_bed_weight(settled):
    loop, res = settled
    s = loop.de.state
    assert s.n >= 2000 and s.active.all()
    weight = 9.81 * float(s.mass.sum())
    loop.step()
    on_plate = -float(loop._f_add[:, 2].sum())
    assert on_plate == pytest.approx(weight, rel=5e-3), res
    # the walls are frictionless: no vertical force on them
    assert abs(loop.de.walls.out_force[:, 2]).max() < 1e-9 * weight
