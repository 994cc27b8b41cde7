"""Random and mutated scenes: geosim either accepts them or says, in one line, what is wrong."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from geosim.errors import ConfigError
from geosim.scene.load import _dump_toml, load_scene

ROOT = Path(__file__).resolve().parents[2]
BASES = {n: tomllib.loads((ROOT / "workflows" / f"{n}.toml").read_text())
         for n in ("tunnel_quick", "beam_sphere", "plate_sphere", "triaxial", "wished_in_place")}


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*prefix, i))


values = st.recursive(
    st.one_of(
        st.booleans(), st.integers(-10**6, 10**6),
        st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
    ),
    lambda inner: st.one_of(st.lists(inner, max_size=3),
                            st.dictionaries(st.text("abcxyz_", min_size=1, max_size=6), inner,
                                            max_size=3)),
    max_leaves=6,
)


@st.composite
def mutated(draw):
    name = draw(st.sampled_from(sorted(BASES)))
    data = copy.deepcopy(BASES[name])
    paths = [p for p in _paths(data) if p]
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(paths))
        parent = data
        try:
            for part in path[:-1]:
                parent = parent[part]
            action = draw(st.sampled_from(["replace", "delete", "add"]))
            if action == "replace":
                parent[path[-1]] = draw(values)
            elif action == "delete" and isinstance(parent, dict):
                parent.pop(path[-1], None)
            elif isinstance(parent, dict):
                parent[draw(st.text("abcdefghij_", min_size=1, max_size=8))] = draw(values)
        except (KeyError, IndexError, TypeError):
            pass
    return data


def _check(path: Path) -> None:
    try:
        load_scene(path)
    except ConfigError as exc:
        msg = str(exc)
        assert "\n" not in msg, msg
        assert msg.startswith(str(path)), msg
        assert len(msg) < 2000


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                   HealthCheck.function_scoped_fixture])
@given(mutated())
def test_mutated_scenes_validate_or_fail_in_one_line(tmp_path, data):
    path = tmp_path / "scene.toml"
    try:
        text = _dump_toml(data)
        tomllib.loads(text)
    except (TypeError, tomllib.TOMLDecodeError, ValueError):
        return  # not representable as TOML (e.g. a key that needs quoting): not a scene file
    path.write_text(text)
    _check(path)


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=200))
def test_arbitrary_bytes_fail_in_one_line(tmp_path, blob):
    path = tmp_path / "scene.toml"
    path.write_bytes(blob)
    _check(path)
