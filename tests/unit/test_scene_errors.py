"""Bad scene input: each kind of mistake gives one ConfigError naming the field and value."""

from __future__ import annotations

import math

import pytest

from geosim.errors import ConfigError
from geosim.scene.load import load_scene


def _set(d: dict, path: list, value):
    for p in path[:-1]:
        d = d[p]
    d[path[-1]] = value


def _delete(d: dict, path: list):
    for p in path[:-1]:
        d = d[p]
    del d[path[-1]]


# (id, mutation, substrings the one-line message must contain)
CASES = [
    ("negative sphere stiffness", lambda d: _set(d, ["de_zone", "particles", "kn"], -1.0),
     ["de_zone.particles.kn: must be > 0, got -1.0"]),
    ("zero sphere density", lambda d: _set(d, ["de_zone", "particles", "density"], 0.0),
     ["de_zone.particles.density: must be > 0, got 0.0"]),
    ("sphere friction 95 degrees", lambda d: _set(d, ["de_zone", "particles", "friction"], 95.0),
     ["de_zone.particles.friction: must be < 90, got 95.0"]),
    ("Cundall damping 1.5", lambda d: _set(d, ["de_zone", "particles", "damping"], 1.5),
     ["de_zone.particles.damping: must be < 1, got 1.5"]),
    ("negative sphere radius",
     lambda d: _set(d, ["de_zone", "subzones", 0, "radius_mean"], -0.1),
     ["de_zone.subzones[0].radius_mean: must be > 0, got -0.1"]),
    ("negative diameter", lambda d: _set(d, ["tunnel", "diameter"], -4.0),
     ["tunnel.diameter: must be > 0, got -4.0"]),
    ("diameter not a number", lambda d: _set(d, ["tunnel", "diameter"], "big"),
     ["tunnel.diameter", "must be a number", "'big'"]),
    ("unknown key with suggestion", lambda d: d["tunnel"].update(diamter=4.0),
     ["tunnel.diamter", "unknown key", "did you mean 'diameter'"]),
    ("zero domain width", lambda d: _set(d, ["domain", "width"], 0.0),
     ["domain.width: must be > 0, got 0.0"]),
    ("DE zone outside the domain", lambda d: _set(d, ["de_zone", "x"], [-20.0, 3.0]),
     ["de_zone.x", "outside the domain", "[-20.0, 3.0]"]),
    ("probe outside the domain", lambda d: _set(d, ["probes", "crown"], [0.0, 10.0, 5.0]),
     ["probes.crown", "outside the domain"]),
    ("tunnel below the bottom", lambda d: _set(d, ["tunnel", "axis_depth"], 29.0),
     ["tunnel.axis_depth", "below the bottom", "29.0"]),
    ("tunnel above the surface", lambda d: _set(d, ["tunnel", "axis_depth"], 1.5),
     ["tunnel.axis_depth", "above the ground surface"]),
    ("overlapping sub-zones", lambda d: _set(d, ["de_zone", "subzones"], [
        {"name": "a", "z": [-10.0, -7.0], "radius_mean": 0.1},
        {"name": "b", "z": [-8.0, -5.0], "radius_mean": 0.1}]),
     ["de_zone.subzones[1].z", "overlaps"]),
    ("unknown stage kind", lambda d: _set(d, ["stages", 1, "kind"], "dig"),
     ["stages[1].kind", "must be one of", "'dig'"]),
    ("lining before excavation", lambda d: d["stages"].insert(1, {"kind": "line"}),
     ["stages[1].kind", "before the core is excavated"]),
    ("void centre outside the DE zone", lambda d: _set(d, ["stages", 3, "centre"], [8.0, 10.0, -3.0]),
     ["stages[3].centre", "outside the DE zone"]),
    ("dilatancy above friction", lambda d: _set(d, ["materials", "soil", "dilatancy"], 35.0),
     ["materials.soil.dilatancy", "must not exceed the friction angle", "35.0"]),
    ("non-finite modulus", lambda d: _set(d, ["materials", "soil", "young"], math.nan),
     ["materials.soil.young", "finite"]),
    ("infinite depth", lambda d: _set(d, ["domain", "depth"], math.inf),
     ["domain.depth", "finite"]),
    ("missing required field", lambda d: _delete(d, ["tunnel", "diameter"]),
     ["tunnel.diameter", "required"]),
    ("negative sphere radius", lambda d: _set(d, ["de_zone", "subzones", 0, "radius_mean"], -0.1),
     ["de_zone.subzones[0].radius_mean: must be > 0, got -0.1"]),
    ("volume loss of 100 %", lambda d: _set(d, ["stages", 1, "volume_loss"], 1.0),
     ["stages[1].volume_loss", "must be < 1", "1.0"]),
    ("negative volume loss", lambda d: _set(d, ["stages", 1, "volume_loss"], -0.01),
     ["stages[1].volume_loss", "must be >= 0", "-0.01"]),
    ("lining thicker than the radius", lambda d: _set(d, ["tunnel", "lining", "thickness"], 2.5),
     ["tunnel.lining.thickness", "smaller than the tunnel radius", "2.5"]),
    ("lining installed twice", lambda d: _set(d, ["stages", 1, "method"], "lining_contraction"),
     ["stages[2].kind", "lines the tunnel again", "'lining_contraction'"]),
    ("core removed twice", lambda d: d["stages"].insert(2, {"kind": "excavate"}),
     ["stages[2].kind", "removes the tunnel core again"]),
    ("porosity out of range", lambda d: _set(d, ["de_zone", "porosity"], 0.9),
     ["de_zone.porosity", "must be < 0.75", "0.9"]),
    ("range given as a number", lambda d: _set(d, ["de_zone", "y"], 3.0),
     ["de_zone.y", "3.0"]),
    ("unknown material model", lambda d: _set(d, ["materials", "soil", "model"], "plastic"),
     ["materials.soil.model", "must be one of", "'plastic'"]),
    ("material name not defined", lambda d: _set(d, ["domain", "material"], "rock"),
     ["domain.material", "names no material", "'rock'"]),
    ("friction angle of 90 degrees", lambda d: _set(d, ["materials", "soil", "friction"], 90.0),
     ["materials.soil.friction", "must be < 90"]),
    ("Poisson's ratio of 0.5", lambda d: _set(d, ["materials", "lining", "poisson"], 0.5),
     ["materials.lining.poisson", "must be < 0.5"]),
    ("unknown scene kind", lambda d: _set(d, ["kind"], "tunel"),
     ["kind", "did you mean 'tunnel'", "'tunel'"]),
    ("radius spread of 1", lambda d: _set(d, ["de_zone", "subzones", 0, "radius_spread"], 1.0),
     ["de_zone.subzones[0].radius_spread", "must be < 1"]),
    ("zone thinner than its spheres",
     lambda d: _set(d, ["de_zone", "subzones", 0, "radius_mean"], 3.0),
     ["de_zone.subzones[0].z", "thinner than its largest sphere"]),
    ("first stage not initial", lambda d: d["stages"].pop(0),
     ["stages[0].kind", "first stage must be 'initial'"]),
    ("void radii shrinking", lambda d: _set(d, ["stages", 3, "radii"], [0.5, 0.25]),
     ["stages[3].radii[1]", "strictly increasing"]),
    ("negative damping", lambda d: _set(d, ["de_zone", "particles", "damping"], -0.1),
     ["de_zone.particles.damping", "must be >= 0"]),
]


@pytest.mark.parametrize("mutate, expected", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_scene_names_the_field(quick_raw, write_scene, mutate, expected):
    mutate(quick_raw)
    path = write_scene(quick_raw)
    with pytest.raises(ConfigError) as info:
        load_scene(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(str(path) + ": ")
    for part in expected:
        assert part in msg, msg


def test_at_least_twenty_kinds_of_bad_input():
    assert len(CASES) >= 20


def test_empty_file(write_scene):
    with pytest.raises(ConfigError, match="empty"):
        load_scene(write_scene("   \n"))


def test_not_toml(write_scene):
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scene(write_scene("kind = tunnel\n[[[ nonsense"))


def test_missing_file():
    with pytest.raises(ConfigError, match="not found"):
        load_scene("no/such/scene.toml")


@pytest.mark.parametrize(
    "override, expected",
    [
        ("tunnel.diameter=-4.0", "tunnel.diameter: must be > 0, got -4.0"),
        ("tunnel.diamter=4.0", "did you mean 'diameter'"),
        ("stages[9].radii=[1.0]", "no such list item"),
        ("tunnel.diameter", "override must look like path=value"),
        ("stages[3].radii=[0.5, 0.25]", "stages[3].radii[1]"),
    ],
)
def test_bad_overrides(override, expected):
    with pytest.raises(ConfigError) as info:
        load_scene("tunnel_quick", [override])
    assert expected in str(info.value)


def test_override_applies_with_validation():
    s = load_scene("tunnel_quick", ["tunnel.diameter=3.0", "stages[3].radii=[0.5, 1.0]",
                                    "de_zone.porosity=0.4"])
    assert s.tunnel.diameter == 3.0
    assert s.stages[3].radii == [0.5, 1.0]
    assert s.de_zone.porosity == 0.4
