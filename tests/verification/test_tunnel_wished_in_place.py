"""Wished-in-place lining, plane-strain slice: FE thrust and moment against the closed form."""

import pytest

from geosim.verify.tunnel import wished_in_place


@pytest.mark.parametrize("thickness", [0.1, 0.4])  # flexible and stiff linings
def test_lining_forces_match_the_no_slip_closed_form(thickness):
    out = wished_in_place(near=0.4, thickness=thickness)
    assert out["converged"]
    for key, err in out["details"]["errors"].items():
        assert abs(err) < 0.05, (key, out["details"])


def test_contracted_lining_loses_the_closed_form_thrust_and_keeps_its_moments():
    """``lining_contraction``: the wished-in-place lining shrunk by 0.2 % of its area.

    In elastic ground the shrinkage is axisymmetric: the thrust falls everywhere by the
    n = 0 closed form (:func:`~geosim.verify.references.contracted_ring`) and the moments
    stay those of the wished-in-place closed form.
    """
    from geosim.verify.references import contracted_ring

    base = wished_in_place(near=0.4)
    vl = 0.002
    out = wished_in_place(near=0.4, overrides=['stages[1].method="lining_contraction"',
                                               f"stages[1].volume_loss={vl}"])
    assert out["converged"]
    ref = contracted_ring(2.0, 150e6, 0.28, 20e9, 0.2, 0.2, vl)
    for where in ("crown", "spring_line"):
        change = out["details"]["fe"][f"thrust_{where}"] - base["details"]["fe"][f"thrust_{where}"]
        assert change == pytest.approx(ref["thrust_change"], rel=0.02), where
        moment = out["details"]["fe"][f"moment_{where}"]
        assert moment == pytest.approx(out["details"]["reference"][f"moment_{where}"], rel=0.05)
