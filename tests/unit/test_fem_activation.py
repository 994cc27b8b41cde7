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


def _cylinder_shells(n_hoop=12, n_axial=3, radius=2.0, length=1.5):
    """A ring of flat Belytschko-Tsay shells round the y axis (a lining)."""
    from geosim.mesh.arrays import Mesh

    th = np.linspace(0.0, 2 * np.pi, n_hoop, endpoint=False)
    y = np.linspace(0.0, length, n_axial + 1)
    nodes = np.array([[radius * np.sin(t), yy, radius * np.cos(t)] for yy in y for t in th])
    quads = [[j * n_hoop + i, j * n_hoop + (i + 1) % n_hoop, (j + 1) * n_hoop + (i + 1) % n_hoop,
              (j + 1) * n_hoop + i] for j in range(n_axial) for i in range(n_hoop)]
    return Mesh(nodes=nodes, quad4=np.array(quads, np.int64))


def test_a_shell_switched_on_late_is_stress_free_and_answers_only_later_motion():
    # The lining is switched on after its nodes have moved unevenly: a field with in-plane
    # rotations (drilling), hourglass content and bending, and no rotations on the nodes.
    # It must then push on nothing, and respond to later motion exactly as a lining built
    # on the spot would: linear response to the motion since activation.
    from geosim.fem import internal_forces, set_shell_reference

    mesh = _cylinder_shells()
    model = build_model(mesh, [Material(E=20e9, nu=0.2, rho=2500.0)], shell_thickness=0.2)
    rng = np.random.default_rng(7)
    before = 1e-3 * rng.standard_normal(mesh.nodes.shape)
    later = 1e-4 * rng.standard_normal(mesh.nodes.shape)
    later_rot = 1e-4 * rng.standard_normal((model.n_rot, 3))

    st = new_state(model)
    set_active(model, shell_active=np.zeros(len(mesh.quad4), bool))
    st.u[:] = before
    set_active(model, shell_active=np.ones(len(mesh.quad4), bool))
    set_shell_reference(model, st, model.shell_active)
    f = np.zeros_like(st.u)
    m = np.zeros((model.n_rot, 3))
    internal_forces(model, st, f, m)
    assert np.abs(f).max() == 0.0 and np.abs(m).max() == 0.0
    st.u += later
    st.rot += later_rot
    internal_forces(model, st, f, m)

    fresh = new_state(model)
    fresh.u[:] = later
    fresh.rot[:] = later_rot
    f0 = np.zeros_like(f)
    m0 = np.zeros_like(m)
    internal_forces(model, fresh, f0, m0)
    assert np.abs(f0).max() > 1e3  # the later motion does load the lining
    np.testing.assert_allclose(f, f0, rtol=0, atol=1e-9 * np.abs(f0).max())
    np.testing.assert_allclose(m, m0, rtol=0, atol=1e-9 * np.abs(m0).max())
    np.testing.assert_allclose(st.shell_res, fresh.shell_res, rtol=0,
                               atol=1e-9 * np.abs(fresh.shell_res).max())
