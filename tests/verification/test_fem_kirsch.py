"""Kirsch (1898): unlined circular hole, plane strain slice under biaxial far-field stress."""

import math

import numpy as np
import pytest

from geosim.fem.cases import kirsch, run_kirsch


def test_kirsch_field_is_traction_free_at_the_wall_and_far_field_at_infinity():
    srr, stt, srt, ur, _ = kirsch(2.0, np.linspace(0, np.pi / 2, 7), 2.0, -50e3, -100e3, 150e6, 0.28)
    assert np.abs(srr).max() < 1e-9 and np.abs(srt).max() < 1e-9
    # hoop stress at the spring line 3 sz - sx, at the crown 3 sx - sz
    assert stt[0] == pytest.approx(3 * -100e3 + 50e3)
    assert stt[-1] == pytest.approx(3 * -50e3 + 100e3)
    srr, stt, _, _, _ = kirsch(1e6, 0.0, 2.0, -50e3, -100e3, 150e6, 0.28)
    assert srr == pytest.approx(-50e3, rel=1e-6) and stt == pytest.approx(-100e3, rel=1e-6)


@pytest.mark.parametrize("integration", ["one_point", "full"])
def test_hoop_stress_and_wall_displacement_within_3_percent(integration):
    r = run_kirsch(16, integration=integration)
    assert r["result"].converged
    assert r["error_hoop"] < 0.03
    assert r["error_ur"] < 0.03


def test_kirsch_convergence_rate():
    e8, e16 = run_kirsch(8), run_kirsch(16)
    assert math.log2(e8["error_hoop"] / e16["error_hoop"]) > 1.3
    assert math.log2(e8["error_ur"] / e16["error_ur"]) > 1.5
