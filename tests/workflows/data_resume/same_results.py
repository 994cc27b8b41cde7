"""Comparison of two results files for the resume, crash-safety and determinism tests.

Everything must match except what measures the wall clock: ``stage_wall_time`` and the
timings quoted in ``stage_message`` ("after 200 steps in 0.107 s").
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

TIMED = re.compile(r" in [0-9.e+-]+ s")
CLOCK = ("stage_wall_time",)


def load(path: str | Path):
    import xarray as xr

    with xr.open_dataset(path) as ds:
        return ds.load()


def assert_same_results(a, b, rtol: float = 0.0) -> None:
    """``a`` and ``b`` (paths or datasets) hold the same results: bit for bit when
    ``rtol`` is 0, else every float within ``rtol`` relative to the largest magnitude of
    its variable (NaN where the other is NaN)."""
    a = load(a) if isinstance(a, (str, Path)) else a
    b = load(b) if isinstance(b, (str, Path)) else b
    assert sorted(a.variables) == sorted(b.variables)
    assert {k: v for k, v in a.attrs.items()} == {k: v for k, v in b.attrs.items()}
    for name in a.variables:
        if name in CLOCK:
            continue
        x, y = a[name].values, b[name].values
        assert x.shape == y.shape, name
        if name == "stage_message":
            x = np.array([TIMED.sub("", str(s)) for s in x])
            y = np.array([TIMED.sub("", str(s)) for s in y])
        if x.dtype.kind == "f" and rtol > 0:
            scale = float(np.nanmax(np.abs(x))) if np.isfinite(x).any() else 0.0
            np.testing.assert_allclose(x, y, rtol=rtol, atol=rtol * scale, equal_nan=True,
                                       err_msg=name)
        else:
            np.testing.assert_array_equal(x, y, err_msg=name)


def assert_same_first_stages(whole, part) -> None:
    """``part`` (a results file written part-way through a run) holds the first stages of
    ``whole`` (the uninterrupted run's), bit for bit. Per-check histories are padded to the
    longest stage in the file, so they are compared over ``part``'s length."""
    whole = load(whole) if isinstance(whole, (str, Path)) else whole
    part = load(part) if isinstance(part, (str, Path)) else part
    k = part.sizes["stage"]
    assert 1 <= k <= whole.sizes["stage"]
    assert sorted(part.variables) == sorted(whole.variables)
    assert part.attrs == whole.attrs
    for name in part.variables:
        if name in CLOCK:
            continue
        w = whole[name]
        if "stage" in w.dims:
            w = w.isel(stage=slice(0, k))
        w = w.isel({d: slice(0, part.sizes[d]) for d in w.dims if d != "stage"})
        x, y = w.values, part[name].values
        assert x.shape == y.shape, name
        if name == "stage_message":
            x = np.array([TIMED.sub("", str(s)) for s in x])
            y = np.array([TIMED.sub("", str(s)) for s in y])
        np.testing.assert_array_equal(x, y, err_msg=name)
