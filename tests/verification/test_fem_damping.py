"""Adaptive Rayleigh-quotient damping (paper eqs. 22-24) against fixed coefficients."""

import pytest

from geosim.fem.cases import run_beam, run_footing


def test_beam_adaptive_needs_no_tuning():
    ad = run_beam((20, 4, 4), tol=1e-6)
    assert ad["result"].converged
    c = ad["result"].damping  # the coefficient the adaptive scheme settled on
    fixed = [run_beam((20, 4, 4), tol=1e-6, damping=f * c, max_steps=60_000) for f in (0.5, 1.0, 2.0)]
    best = min(r["steps"] for r in fixed if r["result"].converged)
    assert ad["steps"] <= 1.2 * best
    # a badly chosen fixed coefficient costs much more
    assert max(r["steps"] for r in fixed) > 1.4 * ad["steps"]
    # same answer whichever damping
    for r in fixed:
        assert r["value"] == pytest.approx(ad["value"], rel=1e-4)


@pytest.mark.slow
def test_footing_adaptive_against_fixed():
    ad = run_footing(0.0, n_fine=6, n_inc=12)
    fixed = [run_footing(0.0, n_fine=6, n_inc=12, damping=c) for c in (0.01, 0.05)]
    assert ad["converged"] and all(r["converged"] for r in fixed)
    best = min(r["steps"] for r in fixed)
    assert ad["steps"] <= 1.2 * best
