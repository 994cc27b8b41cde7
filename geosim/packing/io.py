"""Packing files (netCDF via xarray) and a cache keyed by the generating parameters.

File layout
-----------
dimensions : ``particle``, ``xyz`` (3)
variables  : ``position (particle, xyz)`` m, ``radius (particle)`` m,
             ``subzone (particle)`` int32 (index into the ``subzone_names`` attribute)
attributes : ``geosim_packing_version``, ``parameters`` (canonical JSON of everything that
             generated the packing), ``cache_key`` (its hash), and measured figures
             (``porosity``, ``coordination``, ...), numbers or strings only.

A file is written to a temporary name in the same folder and renamed, so a killed run never
leaves a half-written packing.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from geosim.errors import PackingError
from geosim.packing.flip import Packing

log = logging.getLogger(__name__)

#: Bump when the generation method changes, so old cache entries are not reused.
PACKING_VERSION = 1

#: Packings shipped with geosim, named as in the cache: the built-in default scene's, so
#: that a fresh install's first run does not spend its first minute and a half packing.
#: ``tests/unit/test_shipped_packing.py`` checks that each is what the packer builds.
SHIPPED_DIR = Path(__file__).resolve().parent / "shipped"


def default_cache_dir() -> Path:
    """Where packings are cached across runs: ``$GEOSIM_CACHE_DIR/packings``, else
    ``~/.cache/geosim/packings`` (``$XDG_CACHE_HOME`` when set). A packing is named by the
    hash of everything that generates it, so any run of any scene may reuse it."""
    root = os.environ.get("GEOSIM_CACHE_DIR")
    if root:
        return Path(root) / "packings"
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "geosim" / "packings"


def cache_key(parameters: dict) -> str:
    """Hex SHA-256 (first 16 digits) of the canonical JSON of ``parameters`` + version."""
    text = json.dumps({"version": PACKING_VERSION, **parameters}, sort_keys=True,
                      default=_jsonable)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _jsonable(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, tuple):
        return list(x)
    raise TypeError(f"not JSON-serialisable: {type(x).__name__}")


def _attr(v):
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, (int, float, str, np.integer, np.floating)):
        return v
    return json.dumps(v, default=_jsonable)


def write_packing(path: str | Path, packing: Packing, parameters: dict | None = None) -> Path:
    """Write ``packing`` atomically to ``path`` (netCDF4); returns the path.

    Parameters
    ----------
    path : str or Path
    packing : Packing
    parameters : dict, optional
        Generating parameters, stored as canonical JSON with their cache key.
    """
    import xarray as xr

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    attrs = {k: _attr(v) for k, v in packing.attrs.items()}
    attrs["geosim_packing_version"] = PACKING_VERSION
    if parameters is not None:
        attrs["parameters"] = json.dumps(parameters, sort_keys=True, default=_jsonable)
        attrs["cache_key"] = cache_key(parameters)
    ds = xr.Dataset(
        {
            "position": (("particle", "xyz"), packing.position,
                         {"units": "m", "long_name": "sphere centre"}),
            "radius": (("particle",), packing.radius, {"units": "m", "long_name": "radius"}),
            "subzone": (("particle",), packing.subzone,
                        {"units": "1", "long_name": "radius class (sub-zone) index"}),
        },
        coords={"xyz": ["x", "y", "z"]},
        attrs=attrs,
    )
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="netcdf4")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def read_packing(path: str | Path) -> Packing:
    """Read a packing file written by :func:`write_packing`.

    Raises
    ------
    PackingError
        Missing file or variables.
    """
    import xarray as xr

    path = Path(path)
    if not path.exists():
        raise PackingError(f"packing file {path} does not exist")
    with xr.open_dataset(path, engine="netcdf4") as ds:
        for name in ("position", "radius", "subzone"):
            if name not in ds:
                raise PackingError(f"packing file {path} has no variable {name!r}")
        attrs = dict(ds.attrs)
        pk = Packing(ds["position"].values.astype(np.float64),
                     ds["radius"].values.astype(np.float64),
                     ds["subzone"].values.astype(np.int32), attrs)
    return pk


def cached(parameters: dict, build: Callable[[], Packing], cache_dir: str | Path) -> tuple[
        Packing, Path, bool]:
    """The packing of ``parameters`` from ``cache_dir`` (or shipped with geosim,
    :data:`SHIPPED_DIR`), building and storing it if absent.

    Returns
    -------
    packing, path, hit : Packing, Path, bool
        ``hit`` is True when the file was reused.
    """
    key = cache_key(parameters)
    path = Path(cache_dir) / f"packing-{key}.nc"
    for found in (path, SHIPPED_DIR / path.name):
        if not found.exists():
            continue
        try:
            pk = read_packing(found)
            if pk.attrs.get("cache_key") == key:
                log.info("packing cache hit: %s", found)
                return pk, found, True
        except (OSError, ValueError, PackingError) as exc:
            log.warning("ignoring unreadable cache file %s: %s", found, exc)
    pk = build()
    write_packing(path, pk, parameters)
    return pk, path, False
