"""Every shipped scene validates, and the resolved scene round-trips through TOML."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from geosim.scene.load import load_scene, scene_to_toml, validate_scene

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted((ROOT / "workflows").glob("*.toml"))


def test_the_required_workflows_ship():
    names = {p.stem for p in SHIPPED}
    assert {"tunnel_void", "tunnel_quick", "beam_sphere", "plate_sphere", "triaxial"} <= names


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_scene_validates_and_round_trips(path):
    scene = load_scene(path)
    again = validate_scene(tomllib.loads(scene_to_toml(scene)))
    assert again == scene


def test_default_scene_is_tunnel_quick():
    assert load_scene(None).name == "tunnel_quick"


def test_paper_tunnel_follows_tables_ii_and_iii():
    s = load_scene("tunnel_void")
    soil = s.materials["soil"]
    assert (soil.young, soil.poisson, soil.friction) == (150e6, 0.28, 30.0)
    assert s.tunnel.diameter == 4.0 and s.stages[0].k0 == 0.39
    assert [z.radius_mean for z in s.de_zone.subzones] == [0.065, 0.14]
    assert s.stages[-1].radii == [0.25, 0.5, 0.75, 1.0, 1.25, 1.5]
    assert s.de_zone.particles.kn == 0.75e9 and s.de_zone.particles.ks_kn == 0.02


def test_matched_ground_weight_makes_the_zone_weigh_what_the_ground_does():
    # the packed zone (porosity ~0.5 with its loose layers along the facets) at the soil's
    # unit weight: sphere mass = soil density x zone volume, whatever the packing
    from types import SimpleNamespace

    import numpy as np

    from geosim.geometry.layout import de_zone_volume
    from geosim.stages.coupled import particle_density

    scene = load_scene("tunnel_quick", ["de_zone.match_ground_weight=true"])
    radius = np.random.default_rng(1).uniform(0.12, 0.3, 2000)
    rho = particle_density(scene, SimpleNamespace(radius=radius))
    mass = rho * np.sum(4 / 3 * np.pi * radius**3)
    vol = de_zone_volume(scene)
    assert mass == pytest.approx(scene.materials["soil"].density * vol, rel=1e-12)
    assert particle_density(load_scene("tunnel_quick"), SimpleNamespace(radius=radius)) == 3070.0


def test_a_folder_named_like_a_builtin_scene_does_not_hide_it(tmp_path, monkeypatch):
    # a run's output folder is named after its scene: resuming from beside it must still
    # find the built-in scene, and any other folder is refused by name
    from geosim.errors import ConfigError

    monkeypatch.chdir(tmp_path)
    (tmp_path / "tunnel_quick").mkdir()
    (tmp_path / "results").mkdir()
    assert load_scene("tunnel_quick").name == "tunnel_quick"
    with pytest.raises(ConfigError, match="'results' is a folder, not a scene file"):
        load_scene("results")
