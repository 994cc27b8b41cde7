"""Per-sphere contact force (what the results keep and the pictures colour spheres by)."""

import numpy as np
import pytest

import geosim.dem as dem
from geosim.dem.measure import sphere_contact_force

E, R, RHO = 1e7, 0.1, 2600.0


def _row(gaps, active=None):
    """Spheres of radius R in a row along x, ``gaps`` the centre distances minus 2R."""
    x = np.concatenate([[0.0], np.cumsum(2 * R + np.asarray(gaps, float))])
    mats = dem.make_materials(E, 0.5, 30.0, RHO)
    st = dem.make_state(np.column_stack([x, 0 * x, 0 * x]), R, mats)
    if active is not None:
        st.active[:] = active
    nl = dem.NeighbourList(skin=0.5 * R)
    nl.build(st)
    return st, mats, nl


def test_each_sphere_carries_the_forces_of_its_contacts():
    # overlaps 1 mm and 2 mm, then a gap: K_n = E R for equal spheres (2ER in series twice)
    st, mats, nl = _row([-1e-3, -2e-3, 5e-3])
    f = sphere_contact_force(st, mats, nl)
    k = E * R
    np.testing.assert_allclose(f, [k * 1e-3, k * 3e-3, k * 2e-3, 0.0], rtol=1e-12)


def test_removed_spheres_carry_nothing_and_pass_nothing():
    st, mats, nl = _row([-1e-3, -2e-3], active=[True, False, True])
    f = sphere_contact_force(st, mats, nl)
    assert f.tolist() == [0.0, 0.0, 0.0]


def test_shear_history_counts_in_the_magnitude():
    st, mats, nl = _row([-1e-3])
    assert nl.pair_i.shape[0] == 1
    nl.hist_s[0] = [0.0, 30.0, 40.0]
    f = sphere_contact_force(st, mats, nl)
    fn = E * R * 1e-3
    assert f[0] == pytest.approx(np.hypot(fn, 50.0), rel=1e-12) and f[1] == f[0]
