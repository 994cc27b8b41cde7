"""Patch test: a distorted hex8 mesh under a linear displacement field gives constant stress."""

import numpy as np
import pytest

from geosim.fem import Material, build_model, internal_forces, new_state
from geosim.mesh.structured import box_hex8

E, NU = 30e6, 0.25
A = np.array([[1.0e-3, 2.0e-4, -3.0e-4], [5.0e-4, -8.0e-4, 1.0e-4], [-2.0e-4, 6.0e-4, 4.0e-4]])


def distorted_block(seed=3):
    mesh = box_hex8((3, 3, 3), (1.0, 1.2, 0.9))
    x = mesh.nodes
    inner = np.flatnonzero(np.all((x > 1e-9) & (x < np.array([1.0, 1.2, 0.9]) - 1e-9), axis=1))
    rng = np.random.default_rng(seed)
    x[inner] += rng.uniform(-0.09, 0.09, size=(len(inner), 3))
    return mesh, inner


def hooke(eps):
    lam = E * NU / ((1 + NU) * (1 - 2 * NU))
    mu = E / (2 * (1 + NU))
    s = 2 * mu * eps + lam * np.trace(eps) * np.eye(3)
    return np.array([s[0, 0], s[1, 1], s[2, 2], s[0, 1], s[1, 2], s[2, 0]])


@pytest.mark.parametrize("integration", ["one_point", "full", "incompatible"])
def test_linear_field_gives_constant_stress_and_balanced_interior(integration):
    mesh, inner = distorted_block()
    model = build_model(mesh, [Material(E=E, nu=NU)], integration=integration)
    st = new_state(model)
    st.u[:] = mesh.nodes @ A.T + np.array([1e-3, -2e-3, 5e-4])
    f = np.zeros_like(st.u)
    internal_forces(model, st, f)
    expect = hooke(0.5 * (A + A.T))
    err = np.abs(st.hex_stress - expect).max() / np.abs(expect).max()
    assert err < 1e-10
    # interior nodes are in equilibrium under a constant stress
    assert np.abs(f[inner]).max() < 1e-10 * np.abs(f).max()
    assert len(inner) == 8


def test_distortion_really_changes_the_element_shapes():
    mesh, _ = distorted_block()
    model = build_model(mesh, [Material(E=E, nu=NU)])
    # non-parallelepiped elements: hourglass vectors differ from the base vectors
    from geosim.fem._hex_kernels import HG

    assert np.abs(model.hex.gamma - HG[None]).max() > 1e-2


def test_incompatible_stiffness_is_symmetric_with_six_rigid_modes():
    # the condensed 24x24 matrices on the distorted mesh: symmetric, singular exactly in
    # the six rigid-body modes (no spurious zero-energy mode)
    mesh, inner = distorted_block()
    model = build_model(mesh, [Material(E=E, nu=NU)], integration="incompatible")
    ke = model.hex.ke
    assert np.abs(ke - ke.transpose(0, 2, 1)).max() < 1e-12 * np.abs(ke).max()
    ev = np.linalg.eigvalsh(ke)
    scale = ev[:, -1:]
    assert np.all(np.abs(ev[:, :6]) < 1e-10 * scale)
    assert np.all(ev[:, 6] > 1e-4 * scale[:, 0])


def test_incompatible_carries_an_initial_stress():
    # a stress set as a stress (geostatic) loads the nodes by V B^T sigma_0 and is then
    # advanced by D B du, as in the other elements
    from geosim.fem import set_initial_stress

    mesh, inner = distorted_block()
    model = build_model(mesh, [Material(E=E, nu=NU)], integration="incompatible")
    st = new_state(model)
    s0 = np.array([-1e5, -2e5, -3e5, 1e4, 0.0, -2e4])
    set_initial_stress(model, st, s0)
    f = np.zeros_like(st.u)
    internal_forces(model, st, f)
    assert np.abs(f[inner]).max() < 1e-10 * np.abs(f).max()
    st.u[:] = mesh.nodes @ A.T
    internal_forces(model, st, f)
    expect = s0 + hooke(0.5 * (A + A.T))
    assert np.abs(st.hex_stress - expect).max() < 1e-10 * np.abs(expect).max()
    assert np.abs(f[inner]).max() < 1e-10 * np.abs(f).max()
