"""Numba cache stamps of geosim kernels follow their imports (``geosim/_numba_cache.py``)."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from geosim import _numba_cache as nc

GEOSIM = Path(nc.__file__).resolve().parent

# A throw-away package shaped like geosim: ``b._k`` inlines a law of package ``a``.
FAKE = {
    "__init__.py": "",
    "a/__init__.py": "",
    "a/law.py": "from numba import njit\n\n\n@njit(cache=True)\ndef f(x):\n    return x + 1.0\n",
    "a/_k.py": "from nbfake.a.law import f\n",
    "b/__init__.py": "",
    "b/_geo.py": "SCALE = 2.0\n",
    "b/_k.py": textwrap.dedent("""\
        from numba import njit

        from nbfake.a import law
        from . import _geo


        @njit(cache=True)
        def g(x):
            return law.f(x) * _geo.SCALE
        """),
    "c/__init__.py": "",
    "c/_k.py": "import numpy\n",
}


@pytest.fixture
def fake(tmp_path: Path) -> Path:
    root = tmp_path / "nbfake"
    for rel, text in FAKE.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    return root


def test_closure_follows_absolute_relative_and_submodule_imports(fake):
    got = {p.relative_to(fake).as_posix() for p in nc.import_closure(fake / "b/_k.py", fake)}
    assert got == {"b/_k.py", "a/law.py", "b/_geo.py"}
    got = {p.relative_to(fake).as_posix() for p in nc.import_closure(fake / "a/_k.py", fake)}
    assert got == {"a/_k.py", "a/law.py"}


def test_stamp_changes_for_dependants_only(fake):
    b, a, c = (nc.source_stamp(fake / f, fake) for f in ("b/_k.py", "a/_k.py", "c/_k.py"))
    (fake / "a/law.py").write_text(FAKE["a/law.py"] + "# edited\n")
    assert nc.source_stamp(fake / "b/_k.py", fake) != b   # another package's law changed
    assert nc.source_stamp(fake / "a/_k.py", fake) != a
    assert nc.source_stamp(fake / "c/_k.py", fake) == c   # independent: cache kept
    (fake / "a/law.py").write_text(FAKE["a/law.py"])      # same content again: same stamp
    assert nc.source_stamp(fake / "b/_k.py", fake) == b


def test_geosim_closures_cross_packages():
    def rel(f):
        return {p.relative_to(GEOSIM).as_posix() for p in nc.import_closure(GEOSIM / f)}

    assert {"interface/_kernels.py", "dem/law.py"} <= rel("interface/_kernels.py")
    assert "fem/_mat_kernels.py" in rel("fem/_hex_kernels.py")
    assert {"dem/_contact_kernels.py", "dem/law.py"} <= rel("dem/_loop_kernels.py")
    assert not any(f.startswith("fem/") for f in rel("dem/_loop_kernels.py"))


def test_every_cached_geosim_kernel_carries_the_closure_stamp():
    from numba.core.caching import FunctionCache
    from numba.core.registry import CPUDispatcher

    checked = 0
    for path in sorted(GEOSIM.rglob("*.py")):
        if "cache=True" not in path.read_text():
            continue
        name = ".".join(("geosim", *path.relative_to(GEOSIM).with_suffix("").parts))
        mod = importlib.import_module(name)
        for obj in vars(mod).values():
            if isinstance(obj, CPUDispatcher) and obj.__module__ == name \
                    and isinstance(obj._cache, FunctionCache):
                loc = obj._cache._impl.locator
                assert getattr(loc, "_geosim_closure", False), f"{name}.{obj.__name__}"
                assert loc.get_source_stamp() == nc.source_stamp(path)
                checked += 1
    assert checked > 50


_RUN = """
import sys
from pathlib import Path
root = Path(sys.argv[1])
sys.path.insert(0, str(root.parent))
import geosim._numba_cache as nc
nc.ROOT = root
from nbfake.b import _k
print(_k.g(1.0), sum(_k.g.stats.cache_hits.values()), sum(_k.g.stats.cache_misses.values()))
"""


def test_cache_reused_then_invalidated_by_an_imported_file(fake, tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), NUMBA_NUM_THREADS="1")

    def run():
        out = subprocess.run([sys.executable, "-c", _RUN, str(fake)], env=env, check=True,
                             capture_output=True, text=True).stdout.split()
        return float(out[0]), int(out[1]), int(out[2])

    assert run() == (4.0, 0, 1)                             # compiled and saved
    assert run() == (4.0, 1, 0)                             # loaded, not recompiled
    (fake / "a/law.py").write_text(FAKE["a/law.py"].replace("x + 1.0", "x + 2.0"))
    assert run() == (6.0, 0, 1)                             # Numba alone would give 4.0
