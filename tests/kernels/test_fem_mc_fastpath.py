"""The elastic case of the hex kernels' Mohr-Coulomb update (``_trial_inside``,
``_point_update``) against the principal stresses of ``numpy.linalg.eigvalsh`` and against
the full update ``stress_update`` it stands in for."""

import math

import numpy as np
import pytest

from geosim.fem._hex_kernels import _point_update, _trial_inside
from geosim.fem._mat_kernels import ELASTIC, MOHR_COULOMB, stress_update

PHI, C = 30.0, 5e3
SPHI, CPHI = math.sin(math.radians(PHI)), math.cos(math.radians(PHI))
K, G = 1.2e8, 6e7


def _voigt_to_matrix(s):
    return np.array([[s[0], s[3], s[5]], [s[3], s[1], s[4]], [s[5], s[4], s[2]]])


def _f_max(s, c, sig_t):
    """Largest yield function value (the main plane and the tension plane), exact."""
    p = np.linalg.eigvalsh(_voigt_to_matrix(s))
    p1, p3 = p[2], p[0]
    return max(p1 - p3 + (p1 + p3) * SPHI - 2 * c * CPHI, p1 - sig_t)


def _margin(s, c):
    pm = (s[0] + s[1] + s[2]) / 3
    d = np.array(s[:3]) - pm
    j2 = 0.5 * (d @ d) + s[3] ** 2 + s[4] ** 2 + s[5] ** 2
    return 1e-6 * (abs(pm) + 2 * math.sqrt(j2 / 3) + 2 * c * CPHI)


def _stresses(rng, n):
    """Random stresses near the yield surface, many of them with two equal principal values."""
    out = []
    for i in range(n):
        p = -rng.uniform(1e3, 2e5)
        q = rng.uniform(0.0, 1.3) * abs(p)
        if i % 3 == 0:  # axisymmetric: a double principal stress (geostatic states)
            lam = (np.array([p + q / 3, p + q / 3, p - 2 * q / 3]) if i % 2
                   else np.array([p + 2 * q / 3, p - q / 3, p - q / 3]))
        else:
            lam = p + q * rng.normal(size=3) / 2
        rot, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        if i % 5 == 0:
            rot = np.eye(3)  # exactly on the axes
        m = rot @ np.diag(lam) @ rot.T
        out.append([m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[1, 2], m[0, 2]])
    return np.array(out)


@pytest.mark.parametrize("c, sig_t", [(C, C / math.tan(math.radians(PHI))), (0.0, 0.0),
                                      (C, 1e3)])
def test_inside_only_when_the_principal_stresses_say_so(c, sig_t):
    rng = np.random.default_rng(11)
    n_inside = n_clear = 0
    for s in _stresses(rng, 3000):
        f = _f_max(s, c, sig_t)
        m = _margin(s, c)
        inside = _trial_inside(s, SPHI, 2 * c * CPHI, sig_t)
        if inside:
            assert f < -0.5 * m, (s, f, m)  # never a point at or outside the surface
            n_inside += 1
        if f < -2 * m:
            assert inside, (s, f, m)  # and every point clearly inside is caught
            n_clear += 1
    assert n_inside > 500 and n_clear > 500


def test_equal_and_zero_stresses():
    assert _trial_inside(np.full(6, 0.0), SPHI, 2 * C * CPHI, 1e9)
    assert not _trial_inside(np.zeros(6), SPHI, 0.0, 0.0)  # apex of a cohesionless soil
    hydro = np.array([-1e5, -1e5, -1e5, 0, 0, 0], float)
    assert _trial_inside(hydro, SPHI, 0.0, 0.0)
    assert not _trial_inside(np.array([np.nan, 0, 0, 0, 0, 0]), SPHI, 0.0, 0.0)
    assert not _trial_inside(np.array([-1e5, -1e5, -1e5, np.inf, 0, 0]), SPHI, 0.0, 0.0)


@pytest.mark.parametrize("kind", [ELASTIC, MOHR_COULOMB])
def test_point_update_equals_the_full_update_bitwise(kind):
    rng = np.random.default_rng(5)
    sig_t = C / math.tan(math.radians(PHI))
    n_plastic = 0
    for s0 in _stresses(rng, 2000):
        de = rng.normal(size=6) * 2e-4 * rng.uniform(0, 1)
        a, b = s0.copy(), s0.copy()
        wa, wb = np.zeros(120), np.zeros(120)
        dva = _point_update(kind, a, de, K, G, C, SPHI, CPHI, SPHI / 3, sig_t, wa, 60)
        dvb = stress_update(kind, b, de, K, G, C, SPHI, CPHI, SPHI / 3, sig_t, wb)
        assert np.array_equal(a, b) and dva == dvb
        n_plastic += dvb != 0.0
    if kind == MOHR_COULOMB:
        assert n_plastic > 100
