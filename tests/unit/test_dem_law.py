"""The scalar contact law that the sphere loop, the walls and the interface share."""

from __future__ import annotations

import numpy as np
import pytest

from geosim.dem.law import linear_contact, pair_parameters, series

YOUNG = np.array([1e7, 4e7])
RATIO = np.array([0.5, 0.02])
TANF = np.tan(np.deg2rad([30.0, 35.0]))
BETA = np.array([0.5, 0.2])
ETA = np.array([0.3, 0.1])


def test_stiffness_convention_is_yades_frictmat():
    """K_n = 2E1r1E2r2/(E1r1 + E2r2) (eq. 6a with k = 2Er); YADE gives 1e6 N/m for
    E = 1e7 Pa, r = 0.1 m (measured on YADE 2023.02a)."""
    k_n, k_s, tan_phi, k_r, eta_r = pair_parameters(0.1, 0, 0.1, 0, YOUNG, RATIO, TANF, BETA,
                                                    ETA)
    assert k_n == pytest.approx(1e6, rel=1e-14)
    assert k_s == pytest.approx(0.5e6, rel=1e-14)
    r1, r2 = 0.1, 0.05
    k_n, k_s, tan_phi, k_r, eta_r = pair_parameters(r1, 0, r2, 1, YOUNG, RATIO, TANF, BETA,
                                                    ETA)
    e1, e2 = YOUNG
    assert k_n == pytest.approx(2 * e1 * r1 * e2 * r2 / (e1 * r1 + e2 * r2), rel=1e-14)
    assert k_s == pytest.approx(series(2 * e1 * r1 * 0.5, 2 * e2 * r2 * 0.02), rel=1e-14)
    assert tan_phi == pytest.approx(np.tan(np.deg2rad(30.0)))
    r = 0.5 * (r1 + r2)
    assert k_r == pytest.approx(0.2 * k_s * r * r)  # eq. 9, smaller β
    assert eta_r == pytest.approx(0.1 * r)  # eq. 10, smaller η


def _call(hist_s, hist_r, dv=(0.0, 0.0, 0.0), wi=(0.0, 0.0, 0.0), wj=(0.0, 0.0, 0.0),
          delta=1e-3, dt=1e-4, k_n=1e6, k_s=5e5, tan_phi=0.5, k_r=10.0, eta_r=0.01):
    return linear_contact(1.0, 0.0, 0.0, delta, 0.1, 0.1, *dv, *wi, *wj, k_n, k_s, tan_phi,
                          k_r, eta_r, dt, hist_s, hist_r, 0, True)


def test_shear_spring_increments_and_caps_at_mohr_coulomb():
    hs = np.zeros((1, 3))
    hr = np.zeros((1, 3))
    fn, fsx, fsy, fsz, *_ = _call(hs, hr, dv=(0.0, 1e-3, 0.0))
    assert fn == pytest.approx(1e3)  # K_n δ (eq. 4a)
    assert (fsx, fsy, fsz) == pytest.approx((0.0, 5e5 * 1e-3 * 1e-4, 0.0))  # eq. 4b, on i
    assert hs[0] == pytest.approx([0.0, fsy, 0.0])
    for _ in range(100_000):
        fn, fsx, fsy, fsz, *_ = _call(hs, hr, dv=(0.0, 1e-3, 0.0))
    assert np.hypot(fsy, fsz) == pytest.approx(0.5 * fn, rel=1e-12)  # eq. 7


def test_rolling_moment_opposes_relative_rotation_and_caps():
    hs = np.zeros((1, 3))
    hr = np.zeros((1, 3))
    out = _call(hs, hr, wi=(0.0, 0.0, 1.0))  # i spins about z, in the contact plane
    mr = np.array(out[4:])
    assert mr == pytest.approx([0.0, 0.0, -10.0 * 1.0 * 1e-4])  # −k_r ω dt (eqs. 8–9)
    for _ in range(10_000):
        out = _call(hs, hr, wi=(0.0, 0.0, 1.0))
    assert np.linalg.norm(out[4:]) == pytest.approx(0.01 * 1e3, rel=1e-12)  # η r |F_n|
    # twist about the normal is not resisted (paper: rolling = in-plane component)
    hs2 = np.zeros((1, 3))
    hr2 = np.zeros((1, 3))
    out = _call(hs2, hr2, wi=(1.0, 0.0, 0.0))
    assert np.allclose(out[4:], 0.0)
