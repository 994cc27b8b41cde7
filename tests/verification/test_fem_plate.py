"""Simply supported square plate of Belytschko-Tsay shells against the Navier series.

a = 10 m, Table I material (E = 150 MPa, nu = 0.2), uniform load 100 Pa; thin (t = 0.1 m)
and thick (t = 1 m, with the Mindlin correction by Wang's relation).
"""

import math

import numpy as np
import pytest

from geosim.fem import shell_resultants
from geosim.fem.cases import PLATE, navier_plate_centre, navier_plate_moment, run_plate


def test_navier_series_against_the_tabulated_coefficient():
    # Timoshenko & Woinowsky-Krieger: w = 0.00406 q a^4 / D (independent of nu)
    p = PLATE
    D = p["E"] * p["t"] ** 3 / (12 * (1 - p["nu"] ** 2))
    w = navier_plate_centre(p["a"], p["t"], p["E"], p["nu"], p["q"], shear=False)
    assert w == pytest.approx(0.00406 * p["q"] * p["a"] ** 4 / D, rel=1e-3)


def test_thin_plate_10x10_and_rate():
    r5, r10, r20 = run_plate(5), run_plate(10), run_plate(20)
    for r in (r5, r10, r20):
        assert r["result"].converged
    assert abs(r10["error"]) < 5e-3
    assert abs(r20["error"]) < abs(r10["error"])
    rate = math.log2(abs(r10["error"]) / abs(r20["error"]))
    assert rate > 1.5


def test_thick_plate_with_mindlin_correction():
    r = run_plate(10, t=1.0)
    kirchhoff = navier_plate_centre(10.0, 1.0, 150e6, 0.2, 100.0, shear=False)
    assert r["reference"] > kirchhoff * 1.01  # the shear correction matters here
    assert abs(r["error"]) < 5e-3


def test_bending_moment_resultants_near_the_centre():
    r = run_plate(10)
    res = shell_resultants(r["model"], r["state"])
    x = r["model"].mesh.nodes[r["model"].mesh.quad4].mean(axis=1)
    i = int(np.argmin(np.linalg.norm(x[:, :2] - 4.5, axis=1)))  # element centred at (4.5, 4.5)
    mx, my = navier_plate_moment(x[i, 0], x[i, 1], 10.0, 0.1, 150e6, 0.2, 100.0)
    # M = int z sigma dz: sagging (tension at the bottom, z < 0) is negative
    assert -res["M"][i, 0] == pytest.approx(mx, rel=0.02)
    assert -res["M"][i, 1] == pytest.approx(my, rel=0.02)
    assert np.abs(res["N"]).max() < 1e-6 * np.abs(res["M"]).max()
