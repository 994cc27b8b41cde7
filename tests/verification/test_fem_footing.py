"""Smooth rigid strip footing on weightless Mohr-Coulomb ground: Prandtl's collapse load.

The 2x2x2 B-bar element is used: the one-point element's hourglass resistance keeps
hardening in the yielded zone (docs/validation_fem.md, section 6).
"""

import math

import numpy as np
import pytest

from geosim.fem.cases import prandtl, run_footing


def test_prandtl_factors():
    assert prandtl(1.0, 0.0) == pytest.approx(2 + math.pi)
    # N_c(20 deg) = 14.83, N_c(30 deg) = 30.14 (Prandtl 1920; Reissner 1924 for N_q)
    assert prandtl(1.0, 20.0) == pytest.approx(14.835, abs=2e-3)
    assert prandtl(1.0, 30.0) == pytest.approx(30.140, abs=2e-3)


@pytest.mark.slow
@pytest.mark.parametrize("phi, n_fine", [(0.0, 12), (20.0, 10)])
def test_collapse_load_within_5_percent(phi, n_fine):
    r = run_footing(phi, n_fine=n_fine, n_inc=10, settle=0.1, ramp=1000, tol=1e-6,
                    integration="full")
    assert r["converged"]
    p = r["pressures"] / r["reference"]
    assert abs(p[-1] - 1.0) < 0.05
    # a limit load, not an elastic response: the last 20 % of the settlement adds < 1.5 %
    assert p[-1] - p[-3] < 0.015
    assert np.all(np.diff(p) > -1e-3)
