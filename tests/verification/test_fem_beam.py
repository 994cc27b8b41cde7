"""Clamped-clamped beam under uniform pressure against Timoshenko beam theory (Cowper's kappa).

Geometry L = 10 m, b = h = 0.5 m, Table I material (E = 30 MPa, nu = 0.25), q = 1 kN/m.
The 3-D solid with fully fixed end faces is a little stiffer than beam theory (about
0.6 % here, REFERENCES.md), so the error does not vanish under refinement; the one-point
element converges to that 3-D value from the stiff side.
"""

import math

import pytest

from geosim.fem.cases import run_beam, timoshenko_clamped_udl


def test_reference_formula():
    # Euler-Bernoulli part qL^4/384EI plus the shear part qL^2/(8 kappa G A)
    w = timoshenko_clamped_udl(10.0, 0.5, 0.5, 30e6, 0.25, 1e3)
    eb = 1e3 * 1e4 / (384 * 30e6 * 0.5**4 / 12)
    assert w == pytest.approx(eb * (1 + 0.0295), rel=1e-3)


def test_coarse_meshes_converge_from_the_stiff_side():
    e1 = run_beam((10, 2, 2))
    e2 = run_beam((20, 4, 4))
    assert e1["result"].converged and e2["result"].converged
    assert e1["error"] < e2["error"] < 0.0
    assert abs(e2["error"]) < 0.035  # 4x4x20: 2.9 % stiff (see docs/validation_fem.md)
    rate = math.log2(e1["error"] / e2["error"])
    assert rate > 1.2


@pytest.mark.slow
def test_three_meshes_rate_and_extrapolated_limit():
    errs = [run_beam(n, tol=1e-6)["error"] for n in ((10, 2, 2), (20, 4, 4), (40, 8, 8))]
    d1, d2 = errs[0] - errs[1], errs[1] - errs[2]
    p = math.log2(d1 / d2)
    # Observed order of the one-point element in bending (measured 1.49): below 1.2 the
    # element would not be converging as it should, above 2.5 (beyond second order) the
    # three errors would not be in the asymptotic range and the extrapolation below is moot.
    assert 1.2 < p < 2.5
    limit = errs[2] + (errs[2] - errs[1]) / (2**p - 1)
    # the extrapolated 3-D limit is within 1 % of Timoshenko, on the stiff side
    assert -0.01 < limit < 0.0
    assert abs(errs[2]) < 0.016
