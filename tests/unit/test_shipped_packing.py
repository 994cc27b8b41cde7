"""The packing shipped with geosim for the built-in default scene is the one its packer
builds, and a run finds it without packing."""

from __future__ import annotations

import numpy as np
import pytest

from geosim.packing.commands import build_zone, zone_parameters
from geosim.packing.io import SHIPPED_DIR, cache_key, cached, read_packing
from geosim.scene.load import load_scene


def _shipped_path():
    key = cache_key(zone_parameters(load_scene("tunnel_quick")))
    return SHIPPED_DIR / f"packing-{key}.nc"


def test_the_default_scene_has_its_packing_shipped():
    path = _shipped_path()
    assert path.exists(), (
        f"no shipped packing {path.name} for tunnel_quick's DE zone (its packing parameters "
        "changed): rebuild it with `geosim pack` and copy it from the cache into "
        f"{SHIPPED_DIR}, removing the old file")
    assert len(list(SHIPPED_DIR.glob("packing-*.nc"))) == 1, "stale shipped packings"


def test_a_run_takes_the_shipped_packing_without_building(tmp_path):
    params = zone_parameters(load_scene("tunnel_quick"))
    pk, where, hit = cached(params, lambda: pytest.fail("packed again"), tmp_path)
    assert hit and where == _shipped_path()
    assert pk.position.shape[0] > 2000


@pytest.mark.slow
def test_the_shipped_packing_is_what_the_packer_builds():
    scene = load_scene("tunnel_quick")
    shipped = read_packing(_shipped_path())
    built = build_zone(scene)
    np.testing.assert_array_equal(built.radius, shipped.radius)
    np.testing.assert_array_equal(built.subzone, shipped.subzone)
    # the same code on the same numbers gives the same bits; allow for another BLAS
    np.testing.assert_allclose(built.position, shipped.position, rtol=0, atol=1e-9)
