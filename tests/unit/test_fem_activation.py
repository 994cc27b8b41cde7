"""Geostatic initial stress, element activation masks (excavation), reset of displacements."""

import numpy as np

from geosim.fem import (
    BoundaryConditions,
    Material,
    build_model,
    geostatic_stress,
    new_state,
    reset_displacements,
    set_active,
    set_initial_stress,
    solve,
)
from geosim.fem.relaxation import Relaxation
from geosim.mesh.structured import box_hex8


def _ground():
    mesh = box_hex8((4, 4, 4), (4.0, 4.0, 4.0), (0.0, 0.0, -4.0))
    model = build_model(mesh, [Material(E=50e6, nu=0.3, rho=2000.0)])
    st = new_state(model)
    set_initial_stress(model, st, geostatic_stress(model, K0=0.5))
    bc = (BoundaryConditions.empty(model).fix("zmin").fix("xmin", "x").fix("xmax", "x")
          .fix("ymin", "y").fix("ymax", "y").gravity())
    return mesh, model, st, bc


def test_geostatic_stress_is_in_equilibrium_with_gravity():
    mesh, model, st, bc = _ground()
    r = solve(model, st, bc, tol=1e-10)
    assert r.converged
    assert np.abs(st.u).max() < 1e-12
    s = st.hex_stress[:, 0, :]
    zc = mesh.nodes[model.hex.conn, 2].mean(axis=1)
    assert np.allclose(s[:, 2], -2000 * 9.81 * (-zc))
    assert np.allclose(s[:, 0], 0.5 * s[:, 2])


def test_excavation_by_mask_moves_the_ground_into_the_opening():
    mesh, model, st, bc = _ground()
    solve(model, st, bc, tol=1e-10)
    reset_displacements(model, st)
    xc = mesh.nodes[model.hex.conn].mean(axis=1)
    core = (np.abs(xc[:, 0] - 2) < 1) & (np.abs(xc[:, 1] - 2) < 1) & (xc[:, 2] > -2)  # 2x2x2 pit
    set_active(model, hex_active=~core)
    bc2 = BoundaryConditions.empty(model)
    bc2.fixed[:], bc2.u_presc[:] = bc.fixed, bc.u_presc
    bc2.gravity()  # gravity of the active elements only
    rel = Relaxation(model, st)
    r = solve(model, st, bc2, tol=1e-7, relax=rel)
    assert r.converged, r.message
    # the node inside the pit belongs to no active element: frozen, not free
    inside = np.flatnonzero(np.all(np.isclose(mesh.nodes, [2.0, 2.0, -1.0]), axis=1))
    assert rel.m_t[inside].max() == 0.0 and np.abs(st.u[inside]).max() == 0.0
    # the pit floor heaves (unloading) and the removed elements kept their stress
    floor = np.flatnonzero(np.all(np.isclose(mesh.nodes, [2.0, 2.0, -2.0]), axis=1))
    assert st.u[floor, 2].item() > 1e-6
    assert np.all(st.hex_stress[core, 0, 2] < 0)
    # inactive elements contribute no force
    assert np.abs(st.scratch["fe"][core]).max() == 0.0
