"""Wished-in-place lining, plane-strain slice: FE thrust and moment against the closed form."""

import pytest

from geosim.verify.tunnel import wished_in_place


@pytest.mark.parametrize("thickness", [0.1, 0.4])  # flexible and stiff linings
def test_lining_forces_match_the_no_slip_closed_form(thickness):
    out = wished_in_place(near=0.4, thickness=thickness)
    assert out["converged"]
    for key, err in out["details"]["errors"].items():
        assert abs(err) < 0.05, (key, out["details"])
