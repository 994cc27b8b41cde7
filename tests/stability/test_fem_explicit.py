"""Explicit integration with physical mass: bounded energy at 0.9 of the Gerschgorin step,
a clear StabilityError when the step is far above it."""

import numpy as np
import pytest

from geosim.errors import StabilityError
from geosim.fem import BoundaryConditions, Material, Relaxation, build_model, new_state
from geosim.mesh.structured import box_hex8, rect_quad4


def _step_energy(rel, st, bc):
    """One step; returns the leapfrog invariant E^n = 1/2 v^{n-1/2} M v^{n+1/2} + 1/2 x^n . F(x^n),
    exactly conserved by undamped central differences on a linear system."""
    x, v, r, w = st.u.copy(), st.v.copy(), st.rot.copy(), st.omega.copy()
    rel.step(bc)
    kin = 0.5 * (np.sum(rel.m_t * v * st.v) + np.sum(rel.m_r * w * st.omega))
    pot = 0.5 * (np.sum(x * rel.f) + np.sum(r * rel.m))
    return kin + pot


@pytest.mark.parametrize("kind", ["hex", "shell"])
def test_undamped_energy_is_bounded_at_0_9_of_the_bound(kind):
    if kind == "hex":
        mesh = box_hex8((6, 2, 2), (3.0, 0.5, 0.5))
        model = build_model(mesh, [Material(E=30e6, nu=0.25, rho=2600.0)])
        fix = "xmin"
    else:
        mesh = rect_quad4((6, 6), (3.0, 3.0))
        model = build_model(mesh, [Material(E=150e6, nu=0.2, rho=2600.0)], shell_thickness=0.1)
        fix = "boundary"
    st = new_state(model)
    x = mesh.nodes
    # a smooth initial shape (low modes), released from rest
    st.u[:, 2] = 1e-3 * (x[:, 0] / 3.0) ** 2 if kind == "hex" else (
        1e-3 * np.sin(np.pi * x[:, 0] / 3.0) * np.sin(np.pi * x[:, 1] / 3.0))
    bc = BoundaryConditions.empty(model).fix(fix)
    st.u[bc.fixed] = 0.0
    rel = Relaxation(model, st, mass="physical", damping=0.0, safety=0.9)
    energies = np.array([_step_energy(rel, st, bc) for _ in range(3000)])
    drift = np.abs(energies - energies[0]).max() / energies[0]
    assert drift < 1e-8
    assert np.abs(st.u).max() > 1e-5  # it really oscillated


def test_step_far_above_the_bound_raises_stability_error():
    mesh = box_hex8((4, 2, 2), (2.0, 0.5, 0.5))
    model = build_model(mesh, [Material(E=30e6, nu=0.25, rho=2600.0)])
    st = new_state(model)
    st.u[:] = np.random.default_rng(3).normal(0, 1e-6, st.u.shape)
    bc = BoundaryConditions.empty(model).fix("xmin")
    rel = Relaxation(model, st, mass="physical", damping=0.0)
    rel.dt = 4.0 * rel.dt_crit  # bypass the check on purpose
    with pytest.raises(StabilityError, match="non-finite"):
        for _ in range(20000):
            rel.step(bc)
