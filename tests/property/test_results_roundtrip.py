"""The results file round-trips through netCDF and xarray unchanged."""

from __future__ import annotations

import numpy as np
import xarray as xr
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from geosim.results.dataset import ResultsLayout, StageSnapshot, build_dataset, write_dataset

floats = st.floats(-1e9, 1e9, allow_nan=False, width=64)


@st.composite
def runs(draw):
    n_stage = draw(st.integers(1, 3))
    n_sec, n_ang, n_node, n_el, n_sx = (draw(st.integers(1, 3)), draw(st.integers(2, 6)),
                                        draw(st.integers(1, 6)), draw(st.integers(1, 4)),
                                        draw(st.integers(1, 4)))
    probes = draw(st.lists(st.text("abcxyz_", min_size=1, max_size=5), max_size=2, unique=True))
    layout = ResultsLayout(
        sections=np.sort(draw(arrays(float, n_sec, elements=floats, unique=True))),
        angles=np.linspace(0, 360, n_ang, endpoint=False), probe_names=probes,
        node_position=draw(arrays(float, (n_node, 3), elements=floats)),
        surface_x=np.sort(draw(arrays(float, n_sx, elements=floats, unique=True))),
        element_nodes=draw(arrays(np.int64, (n_el, 8), elements=st.integers(0, n_node - 1))),
    )
    snaps = []
    for k in range(n_stage):
        nc = draw(st.integers(0, 4))
        snaps.append(StageSnapshot(
            name=f"s{k}", kind=draw(st.sampled_from(["initial", "excavate", "line", "void"])),
            converged=draw(st.booleans()), steps=draw(st.integers(0, 10**6)),
            wall_time=draw(st.floats(0, 1e4)), unbalanced_force=draw(st.floats(0, 10)),
            displacement=draw(arrays(float, (n_node, 3), elements=floats)),
            stress=draw(arrays(float, (n_el, 6), elements=floats)),
            thrust=draw(arrays(float, (n_sec, n_ang), elements=floats)),
            shear=draw(arrays(float, (n_sec, n_ang), elements=floats)),
            moment=draw(arrays(float, (n_sec, n_ang), elements=floats)),
            probes=draw(arrays(float, (len(probes), 3), elements=floats)),
            settlement=draw(arrays(float, n_sx, elements=floats)),
            history_step=np.arange(nc, dtype=np.int64) * 50,
            history_force=draw(arrays(float, nc, elements=st.floats(0, 10))),
            volume_loss=draw(st.floats(0, 0.1)), message=draw(st.text(max_size=20)),
        ))
    return layout, snaps


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(runs())
def test_results_round_trip(tmp_path, run):
    layout, snaps = run
    ds = build_dataset(layout, snaps, 'name = "x"\n')
    path = tmp_path / "r.nc"
    write_dataset(ds, path)
    with xr.open_dataset(path) as back:
        back = back.load()
    for name, var in ds.data_vars.items():
        a, b = var.values, back[name].values
        if a.dtype.kind in "OU":
            assert [str(x) for x in a.ravel()] == [str(x) for x in b.ravel()], name
        else:
            np.testing.assert_array_equal(a, b, err_msg=name)
        assert back[name].attrs["units"] == var.attrs["units"]
    assert list(back["stage"].values) == [s.name for s in snaps]
    assert back.attrs["scene"] == 'name = "x"\n'
    import geosim.results.accessor  # noqa: F401  registers ds.geosim

    assert set(back.geosim.lining(stage=0).data_vars) == {"lining_thrust", "lining_shear",
                                                          "lining_moment"}
