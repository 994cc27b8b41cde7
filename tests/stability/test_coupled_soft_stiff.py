"""Soft-on-stiff pairs: a sphere on a shell plate with a contact spring 1e4 times the
element stiffness, and 1e-4 times: stable with the automatic time step of CoupledLoop,
whose bound adds the candidate contact springs to the FE Gerschgorin row sums (eq. 20)."""

from __future__ import annotations

import numpy as np
import pytest

from geosim.errors import SolverError
from geosim.scene.load import load_scene
from geosim.stages.structures import build_structure

BASE = ["plate.elements=[4, 4]", "sphere.position=[5.0, 5.0, 0.05]"]


def _element_stiffness() -> float:
    run = build_structure(load_scene("plate_sphere", BASE))
    return float(run.loop.relax.rows_t.max())  # largest FE row sum, N/m


@pytest.mark.parametrize("factor", [1e4, 1e-4])
def test_pair_is_stable_with_the_automatic_step(factor):
    k_el = _element_stiffness()
    R = 0.05
    young = factor * k_el / R  # equal moduli in series: K_n = E R
    sc = load_scene("plate_sphere", BASE + [f"sphere.interface.kn={young}",
                                            f"sphere.particles.kn={young}"])
    run = build_structure(sc, damping=0.3)
    loop = run.loop
    crit = min(loop.bounds.values())
    assert loop.dt <= crit * (1 + 1e-12)
    z0 = loop.de.state.pos[0, 2].copy()
    ke_max, w_ext = 0.0, 0.0
    for _ in range(40):
        loop.run(1e-12, 1e-12, 50, check_every=50)
        s = loop.de.state
        assert np.isfinite(s.pos).all() and np.isfinite(loop.fe.state.u).all()
        ke = 0.5 * (s.mass[0] * (s.vel[0] ** 2).sum() + s.inertia[0] * (s.angvel[0] ** 2).sum())
        ke += 0.5 * float((loop.relax.m_t * loop.fe.state.v**2).sum())
        ke_max = max(ke_max, ke)
        # upper bound of the work of the loads so far: weight x drop + pressure x |u|
        w_ext = max(w_ext, sc.sphere.weight * max(z0 - s.pos[0, 2], 0.0)
                    + float(np.abs(loop.fe.bc.f_ext).sum() * np.abs(loop.fe.state.u).max()))
    assert ke_max <= w_ext * (1 + 1e-6) + 1e-12
    if factor > 1:
        # the contact springs set the step: a step 1.5x that bound, which the FE and
        # sphere bounds alone would allow, is refused
        b = loop.bounds
        assert min(b.values()) == min(v for k, v in b.items() if "contact" in k)
        with pytest.raises(SolverError):
            type(loop)(fe=loop.fe, de=loop.de, interface=loop.interface, facet_material=1,
                       dt=1.5 * min(b.values()))
