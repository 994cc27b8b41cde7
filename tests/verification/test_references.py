"""The closed-form references themselves: limits, equilibrium, symmetry."""

from __future__ import annotations

import numpy as np
import pytest

from geosim.verify.references import kirsch_wall, lined_tunnel

ANG = np.linspace(0.0, 360.0, 73)
BASE = dict(p_v=180e3, k=0.39, radius=2.0, young=150e6, poisson=0.28,
            lining_young=20e9, lining_poisson=0.2, thickness=0.2)


def test_kirsch_classic_values():
    hoop, _ = kirsch_wall(1.0, 0.0, 1.0, 1.0, 0.25, [0.0, 90.0])
    assert hoop == pytest.approx([-1.0, 3.0])  # crown in tension, spring line 3p
    hoop, u = kirsch_wall(1.0, 1.0, 2.0, 10.0, 0.3, ANG)
    assert np.allclose(hoop, 2.0) and np.allclose(u, -1.0 * 2.0 / (2 * 10.0))


@pytest.mark.parametrize("slip", ["none", "full"])
def test_hydrostatic_lining_has_no_moment_and_lame_thrust(slip):
    r = lined_tunnel(**{**BASE, "k": 1.0}, angle_deg=ANG, slip=slip)
    assert np.allclose(r.moment, 0.0, atol=1e-9 * BASE["p_v"] * 4)
    expected = BASE["p_v"] * BASE["radius"] / (1 + r.compressibility * (1 - BASE["poisson"]))
    assert np.allclose(r.thrust, expected, rtol=1e-12)


@pytest.mark.parametrize("slip", ["none", "full"])
def test_rigid_lining_carries_the_full_in_situ_stress(slip):
    r = lined_tunnel(**{**BASE, "k": 1.0, "lining_young": 1e20}, angle_deg=ANG, slip=slip)
    assert np.allclose(r.thrust, BASE["p_v"] * BASE["radius"], rtol=1e-6)


@pytest.mark.parametrize("slip", ["none", "full"])
def test_flexible_lining_moves_like_the_unlined_wall(slip):
    r = lined_tunnel(**{**BASE, "lining_young": 1e-3}, angle_deg=ANG, slip=slip)
    g = BASE["young"] / (2 * (1 + BASE["poisson"]))
    _, u = kirsch_wall(BASE["p_v"], BASE["k"], BASE["radius"], g, BASE["poisson"], ANG)
    if slip == "none":
        assert np.allclose(r.radial_displacement, u, rtol=1e-6, atol=1e-12)
    assert np.abs(r.thrust).max() < 1e-6 * BASE["p_v"]


def test_full_slip_ring_equilibrium():
    # With no shear traction on the ring, tangential and moment equilibrium of a ring
    # element give dN/ds = dM/ds / R up to sign; with thrust T = -N and M positive for
    # inner-face tension, M + R T is constant round the ring.
    r = lined_tunnel(**BASE, angle_deg=ANG, slip="full")
    s = r.moment + BASE["radius"] * r.thrust
    assert np.ptp(s) < 1e-9 * np.abs(r.moment).max()
    bonded = lined_tunnel(**BASE, angle_deg=ANG, slip="none")
    assert np.ptp(bonded.moment + BASE["radius"] * bonded.thrust) > 1e-3 * np.abs(bonded.moment).max()


def test_k_below_one_bends_the_crown_inwards():
    r = lined_tunnel(**BASE, angle_deg=[0.0, 90.0, 180.0, 270.0])
    crown, spring = r.moment[0], r.moment[1]
    assert crown > 0 > spring  # inner face in tension at the crown for K < 1
    assert r.moment[2] == pytest.approx(crown) and r.moment[3] == pytest.approx(spring)
    assert r.thrust[1] > r.thrust[0] > 0  # the spring line carries the vertical load
    assert r.radial_displacement[0] < r.radial_displacement[1]


def test_shear_is_the_derivative_of_moment():
    fine = np.linspace(0.0, 360.0, 1441)
    r = lined_tunnel(**BASE, angle_deg=fine)
    dm = np.gradient(r.moment, np.radians(fine))[1:-1]  # central differences only
    assert np.allclose(r.shear[1:-1], dm / BASE["radius"], atol=1e-4 * np.abs(r.shear).max())
