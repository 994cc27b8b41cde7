"""Parallel kernels are reproducible: one and two threads give bit-identical forces."""

import numba
import numpy as np
import pytest

from geosim.fem import Material, build_model, internal_forces, new_state, set_initial_stress
from geosim.fem.model import PARALLEL_MIN_ELEMENTS
from geosim.mesh.structured import box_hex8


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two Numba threads")
@pytest.mark.parametrize("integration", ["one_point", "full"])
@pytest.mark.parametrize("kind", ["elastic", "mohr_coulomb"])
def test_one_and_two_threads_agree_bitwise(kind, integration):
    mesh = box_hex8((20, 20, 11), (2.0, 2.0, 1.1))
    assert len(mesh.hex8) >= PARALLEL_MIN_ELEMENTS  # the parallel path is taken
    mat = Material(E=50e6, nu=0.3, kind=kind, c=5e3, phi=30.0, psi=10.0)
    model = build_model(mesh, [mat], integration=integration)
    u = np.random.default_rng(7).normal(0, 1e-3, (mesh.n_nodes, 3))
    out = []
    before = numba.get_num_threads()
    try:
        for threads in (1, 2):
            numba.set_num_threads(threads)
            st = new_state(model)
            set_initial_stress(model, st, np.array([-5e4, -5e4, -1e5, 0, 0, 0]))
            st.u[:] = u
            f = np.zeros_like(u)
            internal_forces(model, st, f)
            out.append((f, st.hex_stress.copy()))
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(out[0][0], out[1][0])
    assert np.array_equal(out[0][1], out[1][1])
    if kind == "mohr_coulomb":
        assert np.any(out[0][1] != -5e4)  # something yielded or moved
