"""Every shipped sweep template validates, member by member."""

from pathlib import Path

import pytest

from geosim.errors import ConfigError
from geosim.sweep.template import validate_members

ROOT = Path(__file__).resolve().parents[2]
TEMPLATES = sorted((ROOT / "templates").glob("*.toml"))


@pytest.mark.parametrize("path", TEMPLATES, ids=[p.stem for p in TEMPLATES])
def test_template_members_validate(path):
    scenes = validate_members(path)
    assert len(scenes) >= 2
    assert len({s.name for _, s in scenes}) == len(scenes)


def test_void_size_template_varies_the_void():
    scenes = validate_members(ROOT / "templates" / "void_size.toml")
    assert [s.stages[3].radii for _, s in scenes] == [[0.25], [0.5], [0.75], [1.0], [1.25], [1.5]]


def test_bad_member_is_named(tmp_path):
    t = tmp_path / "t.toml"
    t.write_text(f'name = "t"\nscene = "{ROOT / "workflows" / "tunnel_quick.toml"}"\n'
                 '[[parameters]]\npath = "tunnel.diameter"\nvalues = [4.0, -1.0]\n')
    with pytest.raises(ConfigError, match=r"tunnel.diameter: must be > 0, got -1.0"):
        validate_members(t)


def test_template_needs_values_or_range(tmp_path):
    t = tmp_path / "t.toml"
    t.write_text('name = "t"\nscene = "tunnel_quick"\n[[parameters]]\npath = "tunnel.diameter"\n')
    with pytest.raises(ConfigError, match="exactly one of"):
        validate_members(t)
