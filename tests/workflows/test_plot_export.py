"""Pictures and VTK export of a results file, and bad results files."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from geosim.cli import main
from geosim.scene.load import load_scene
from geosim.stages.run import run_scene


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    run_scene(load_scene("wished_in_place"), out, say=lambda *_: None)
    return out / "results.nc"


def test_plot_writes_nontrivial_pngs(results, tmp_path):
    from PIL import Image

    res = CliRunner().invoke(main, ["plot", str(results), "-o", str(tmp_path)])
    assert res.exit_code == 0, res.output
    for name in ("lining_forces.png", "lining_polar.png", "convergence.png"):
        img = np.asarray(Image.open(tmp_path / name).convert("L"), dtype=float)
        assert img.shape[0] > 300 and img.shape[1] > 300
        assert img.std() > 5  # not a blank canvas


def test_export_opens_in_pyvista_with_the_fields(results, tmp_path):
    import pyvista as pv
    import xarray as xr

    res = CliRunner().invoke(main, ["export", str(results), "-o", str(tmp_path)])
    assert res.exit_code == 0, res.output
    ds = xr.open_dataset(results)
    grid = pv.read(tmp_path / "mesh_01_excavate.vtu")
    assert grid.n_points == ds.sizes["node"] and grid.n_cells == ds.sizes["element"]
    disp = np.asarray(grid.point_data["displacement"])
    assert np.allclose(disp, ds.node_displacement.sel(stage="excavate").values)
    active = np.asarray(grid.cell_data["active"])
    assert active.sum() < grid.n_cells  # the core is gone
    assert (tmp_path / "results.pvd").read_text().count("<DataSet") == ds.sizes["stage"]


@pytest.mark.parametrize("content", [b"", b"not a netcdf file at all"])
def test_bad_results_file_is_one_line(tmp_path, content):
    bad = tmp_path / "bad.nc"
    bad.write_bytes(content)
    for cmd in ("plot", "export"):
        res = CliRunner().invoke(main, [cmd, str(bad), "-o", str(tmp_path / cmd)])
        assert res.exit_code == 2
        assert "not a netCDF results file" in res.output and "Traceback" not in res.output
        assert not (tmp_path / cmd).exists() or not any((tmp_path / cmd).iterdir())
