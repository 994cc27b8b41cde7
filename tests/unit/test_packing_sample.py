"""Initial sample: reproducible from its seed, compacted to its target; bad input refused."""

from __future__ import annotations

import numpy as np
import pytest

from geosim.errors import ConfigError, PackingError
from geosim.packing.sample import DENSEST_POROSITY, SampleSpec, make_sample

SMALL = dict(n_spheres=300, radius_mean=0.05, radius_spread=0.2, porosity=0.45, seed=11)


@pytest.fixture(scope="module")
def sample():
    return make_sample(SampleSpec(**SMALL))


def test_sample_reaches_target_porosity_and_stress(sample):
    spec = sample.spec
    assert abs(sample.porosity - spec.porosity) <= spec.porosity_tol
    # porosity from the geometry, not from the bookkeeping of the radius scale
    solid = np.sum(4 / 3 * np.pi * sample.radius**3)
    assert 1 - solid / sample.edge**3 == pytest.approx(sample.porosity, abs=1e-9)
    # the servo controls the mean wall stress (to stress_tol = 1 %); growing every radius
    # alike leaves each axis where the sample's own fabric puts it: up to ±18 % in a
    # 300-sphere sample (measured over perturbations of 1e-12 in the growth rate), ±10 %
    # typically (docs/packing.md, Limits)
    assert abs(sample.stress.mean() - spec.stress) < 0.01 * spec.stress
    assert np.all(np.abs(sample.stress - spec.stress) < 0.25 * spec.stress)
    assert sample.unbalanced < 0.01
    assert sample.max_overlap < 0.005
    lo = sample.position - sample.radius[:, None]
    hi = sample.position + sample.radius[:, None]
    assert lo.min() > -0.005 * sample.radius.max()
    assert hi.max() < sample.edge + 0.005 * sample.radius.max()


def test_radii_follow_the_uniform_distribution(sample):
    r = sample.radius / SMALL["radius_mean"]
    assert r.min() >= 0.8 - 1e-12 and r.max() <= 1.2 + 1e-12
    assert abs(r.mean() - 1.0) < 3 * 0.2 / np.sqrt(3 * r.size)


def test_same_seed_same_sample_other_seed_other_sample(sample):
    again = make_sample(SampleSpec(**SMALL))
    np.testing.assert_array_equal(again.radius, sample.radius)
    np.testing.assert_allclose(again.position, sample.position, rtol=0, atol=1e-12)
    other = make_sample(SampleSpec(**{**SMALL, "seed": 12}))
    assert not np.allclose(other.radius, sample.radius)
    # and the seam spheres flipped with it
    for a, b in zip(again.seam_set(), sample.seam_set(), strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


@pytest.mark.parametrize("field, value, words", [
    ("radius_spread", 1.0, "radius_spread"),
    ("radius_spread", 1.5, "radius_spread"),
    ("porosity", 0.25, "porosity"),
    ("porosity", DENSEST_POROSITY - 1e-3, "Kepler"),
    ("n_spheres", 4, "n_spheres"),
])
def test_bad_input_names_the_field(field, value, words):
    with pytest.raises(ConfigError, match=words):
        SampleSpec(**{**SMALL, field: value})


def test_porosity_below_frictionless_jamming_is_a_packing_error():
    # 0.30 is above the crystal limit but far below random close packing in a walled cube
    with pytest.raises(PackingError, match="cannot be reached"):
        make_sample(SampleSpec(**{**SMALL, "n_spheres": 100, "porosity": 0.30}))
