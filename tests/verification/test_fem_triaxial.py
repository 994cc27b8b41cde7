"""Mohr-Coulomb single element, drained triaxial compression (de Souza Neto et al. 2008, ch. 8)."""

import math

import numpy as np
import pytest

from geosim.fem.cases import mc_triaxial_peak, run_triaxial


@pytest.mark.parametrize(
    "phi, psi, c, integration",
    [(30.0, 0.0, 0.0, "one_point"), (30.0, 30.0, 0.0, "one_point"),
     (30.0, 10.0, 20e3, "one_point"), (30.0, 0.0, 0.0, "full")],
)
def test_peak_deviator_and_dilatancy(phi, psi, c, integration):
    r = run_triaxial(phi=phi, psi=psi, c=c, integration=integration)
    ref = mc_triaxial_peak(100e3, c, phi)
    if c == 0:
        s = math.sin(math.radians(phi))
        assert ref == pytest.approx(2 * s * 100e3 / (1 - s))
    assert abs(r["value"] / ref - 1) < 5e-3
    # perfectly plastic plateau: the last increments carry the peak, and the strain
    # increments are plastic: d eps_v / d eps_a = -2 sin(psi) / (1 - sin(psi))
    q = r["q"]
    assert abs(q[-1] / ref - 1) < 5e-3 and abs(q[-2] / ref - 1) < 5e-3
    sp = math.sin(math.radians(psi))
    rate = np.diff(r["eps_v"])[-3:] / np.diff(r["eps_a"])[-3:]
    assert np.all(np.abs(rate - (-2 * sp / (1 - sp))) < 1e-2)
    # the elastic branch is linear with the drained Young's modulus
    i = 1
    assert q[i] / (-r["eps_a"][i]) == pytest.approx(150e6, rel=1e-3)


def test_associated_dilates_more_than_non_associated():
    a = run_triaxial(psi=30.0, n_inc=10)
    b = run_triaxial(psi=0.0, n_inc=10)
    assert a["eps_v"][-1] > b["eps_v"][-1] + 5e-3
