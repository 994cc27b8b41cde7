"""Belytschko-Tsay shell kernel: rigid-body modes of a warped mesh are force free, the
stiffness is symmetric, and a membrane patch reproduces constant stress."""

import numpy as np
import pytest

from geosim.fem import Material, build_model, internal_forces, new_state
from geosim.mesh.structured import rect_quad4


def _warped():
    mesh = rect_quad4((3, 3), (3.0, 3.0))
    rng = np.random.default_rng(5)
    mesh.nodes[:, 2] += rng.uniform(-0.08, 0.08, mesh.n_nodes)  # warped elements
    mesh.nodes[:, :2] += rng.uniform(-0.1, 0.1, (mesh.n_nodes, 2))
    return build_model(mesh, [Material(E=150e6, nu=0.2)], shell_thickness=0.1)


def _forces(model, u, rot):
    st = new_state(model)
    st.u[:], st.rot[:] = u, rot
    f = np.zeros_like(st.u)
    m = np.zeros_like(st.rot)
    internal_forces(model, st, f, m)
    return f, m, st


def test_warping_is_present():
    model = _warped()
    assert np.abs(model.shell.xl[:, :, 2]).max() > 1e-2


@pytest.mark.parametrize("mode", range(6))
def test_rigid_body_modes_are_force_free(mode):
    model = _warped()
    x = model.mesh.nodes[model.rot_nodes]
    t = np.zeros(3)
    th = np.zeros(3)
    (t if mode < 3 else th)[mode % 3] = 1e-3
    u = np.zeros_like(model.mesh.nodes)
    u[model.rot_nodes] = t + np.cross(th, x)
    f, m, _ = _forces(model, u, np.tile(th, (model.n_rot, 1)))
    # scale: forces of a unit-amplitude deformation of the same size
    g, gm, _ = _forces(model, np.random.default_rng(1).normal(0, 1e-3, u.shape),
                       np.random.default_rng(2).normal(0, 1e-3, (model.n_rot, 3)))
    assert np.abs(f).max() < 1e-9 * np.abs(g).max()
    assert np.abs(m).max() < 1e-9 * np.abs(gm).max() + 1e-9 * np.abs(g).max()


def test_stiffness_is_symmetric():
    model = _warped()
    rng = np.random.default_rng(3)
    a = (rng.normal(size=(model.n_nodes, 3)), rng.normal(size=(model.n_rot, 3)))
    b = (rng.normal(size=(model.n_nodes, 3)), rng.normal(size=(model.n_rot, 3)))
    fa, ma, _ = _forces(model, *a)
    fb, mb, _ = _forces(model, *b)
    lhs = np.sum(b[0] * fa) + np.sum(b[1] * ma)
    rhs = np.sum(a[0] * fb) + np.sum(a[1] * mb)
    assert lhs == pytest.approx(rhs, rel=1e-10)


def test_flat_membrane_patch_constant_stress():
    mesh = rect_quad4((3, 3), (3.0, 3.0))
    inner = np.flatnonzero((mesh.nodes[:, 0] % 3 > 0) & (mesh.nodes[:, 1] % 3 > 0))
    mesh.nodes[inner, :2] += np.random.default_rng(4).uniform(-0.2, 0.2, (len(inner), 2))
    model = build_model(mesh, [Material(E=150e6, nu=0.2)], shell_thickness=0.1)
    A = np.array([[1e-3, 4e-4], [-2e-4, -5e-4]])
    u = np.zeros_like(mesh.nodes)
    u[:, :2] = mesh.nodes[:, :2] @ A.T
    f, m, st = _forces(model, u, np.zeros((model.n_rot, 3)))
    e = 0.5 * (A + A.T)
    q = 150e6 / (1 - 0.04)
    # resultants are in each element's own frame (e1 along its edge 1-2)
    R = model.shell.frame[:, :2, :2]
    el = np.einsum("sij,jk,slk->sil", R, e, R)
    n_xx = 0.1 * q * (el[:, 0, 0] + 0.2 * el[:, 1, 1])
    assert np.abs(R[:, 0, 1]).max() > 1e-2  # frames really differ
    assert np.allclose(st.shell_res[:, 0], n_xx, rtol=1e-10)
    assert np.allclose(st.shell_res[:, 2], 0.1 * 150e6 / 2.4 * 2 * el[:, 0, 1], rtol=1e-10)
    assert np.abs(f[inner]).max() < 1e-9 * np.abs(f).max()
