"""Pictures and VTK export of a results file, and bad results files."""

from __future__ import annotations

from pathlib import Path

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
    # each picture is reported as it is written, the 3-D views included
    written = [line.removeprefix("wrote ") for line in res.output.splitlines()]
    assert sorted(Path(w).name for w in written) == sorted(p.name for p in tmp_path.glob("*.png"))


def test_plot_and_export_quiet_print_nothing(results, tmp_path):
    for cmd in ("plot", "export"):
        res = CliRunner().invoke(main, [cmd, str(results), "-o", str(tmp_path / cmd), "-q"])
        assert res.exit_code == 0, res.output
        assert res.output == ""
        assert any((tmp_path / cmd).iterdir())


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


def test_export_writes_the_spheres_of_each_stage(results, tmp_path):
    # spheres added to an FE results file as a coupled run writes them (packing order)
    import pyvista as pv
    import xarray as xr

    ds = xr.open_dataset(results).load()
    n_st, n_p = ds.sizes["stage"], 5
    rng = np.random.default_rng(3)
    pos = rng.random((n_st, n_p, 3))
    active = np.ones((n_st, n_p), bool)
    active[-1, 2] = False  # removed by a void in the last stage
    force = rng.random((n_st, n_p)) * 1e3
    ds["particle_radius"] = (("particle",), np.linspace(0.1, 0.2, n_p))
    ds["particle_position"] = (("stage", "particle", "component"), pos)
    ds["particle_active"] = (("stage", "particle"), active)
    ds["particle_contact_force"] = (("stage", "particle"), force)
    path = tmp_path / "with_spheres.nc"
    ds.to_netcdf(path)
    res = CliRunner().invoke(main, ["export", str(path), "-o", str(tmp_path / "vtk")])
    assert res.exit_code == 0, res.output
    last = n_st - 1
    cloud = pv.read(tmp_path / "vtk" / f"particles_{last:02d}_{ds.stage.values[last]}.vtp")
    assert cloud.n_points == n_p - 1
    keep = active[last]
    np.testing.assert_allclose(cloud.points, pos[last, keep])
    np.testing.assert_allclose(cloud.point_data["contact_force"], force[last, keep])
    np.testing.assert_allclose(cloud.point_data["radius"], ds.particle_radius.values[keep])
    np.testing.assert_allclose(cloud.point_data["displacement"], pos[last, keep] - pos[0, keep])
    pvd = (tmp_path / "vtk" / "results.pvd").read_text()
    assert pvd.count('part="1"') == n_st and pvd.count('part="0"') == n_st
