"""The tunnel mesh: all hex8, positive Jacobians, exact volume, shared lining nodes, groups."""

from __future__ import annotations

import numpy as np
import pytest

from geosim.errors import MeshError
from geosim.geometry.layout import fe_volume
from geosim.mesh.build import build_mesh
from geosim.mesh.io import write_vtu
from geosim.mesh.quality import check_jacobians, corner_jacobians, hex_volumes
from geosim.scene.checks import point_in_de_zone
from geosim.scene.load import load_scene, validate_scene


@pytest.fixture(scope="module")
def void_scene():
    return load_scene("tunnel_void")


@pytest.fixture(scope="module")
def void_mesh(void_scene):
    return build_mesh(void_scene)


def _normals(mesh, faces):
    x = mesh.nodes[faces]
    n = np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1])
    return n / np.linalg.norm(n, axis=1)[:, None], x.mean(axis=1)


def test_all_hex8_with_positive_jacobians(void_mesh):
    assert void_mesh.hex8.shape[1] == 8 and len(void_mesh.hex8) > 1000
    det, scaled = corner_jacobians(void_mesh.nodes, void_mesh.hex8)
    assert (det > 0).all()
    assert check_jacobians(void_mesh.nodes, void_mesh.hex8) == pytest.approx(scaled.min())


def test_volume_is_box_minus_de_zone(void_scene, void_mesh):
    vol = hex_volumes(void_mesh.nodes, void_mesh.hex8).sum()
    assert abs(vol / fe_volume(void_scene) - 1) < 0.005


def test_lining_nodes_are_the_soil_wall_nodes(void_mesh):
    m = void_mesh
    lining_nodes = np.unique(m.quad4)
    assert np.isin(lining_nodes, np.unique(m.hex8)).all()
    assert np.array_equal(lining_nodes, m.node_sets["tunnel_wall"])
    # No duplicate nodes anywhere: every coordinate appears once.
    rounded = np.round(m.nodes, 9)
    assert len(np.unique(rounded, axis=0)) == len(m.nodes)
    # The wall nodes lie on the circle of the tunnel.
    x = m.nodes[lining_nodes]
    r = np.hypot(x[:, 0], x[:, 2] + 10.0)
    assert np.allclose(r, 2.0, rtol=1e-9)


def test_face_sets_point_the_documented_way(void_scene, void_mesh):
    m = void_mesh
    n, _ = _normals(m, m.face_sets["ground_surface"])
    assert np.allclose(n, [0, 0, 1])
    n, _ = _normals(m, m.face_sets["bottom"])
    assert np.allclose(n, [0, 0, -1])
    n, c = _normals(m, m.face_sets["tunnel_wall"])
    radial = np.column_stack([c[:, 0], 0 * c[:, 0], c[:, 2] + 10.0])
    assert (np.einsum("ij,ij->i", n, radial) < 0).all()  # towards the axis
    n, c = _normals(m, m.face_sets["de_boundary"])
    probe = c + 0.05 * n
    assert all(point_in_de_zone(void_scene, p) for p in probe)
    assert not any(point_in_de_zone(void_scene, p) for p in c - 0.05 * n)


def test_groups_cover_the_paper_model(void_mesh):
    m = void_mesh
    for name in ("soil", "tunnel_core"):
        assert len(m.cell_sets[name])
    for name in ("ground_surface", "bottom", "side_xmin", "side_xmax", "side_ymin",
                 "side_ymax", "tunnel_wall", "de_boundary"):
        assert len(m.face_sets[name]), name
    assert len(m.shell_sets["lining"]) == len(m.quad4)


def test_vtu_opens_in_meshio_and_pyvista_with_groups(void_mesh, tmp_path):
    import meshio
    import pyvista as pv

    path = write_vtu(void_mesh, tmp_path / "mesh.vtu")
    mm = meshio.read(path)
    assert "tunnel_core" in mm.cell_data and "lining" in mm.cell_data
    grid = pv.read(path)
    assert grid.n_points == void_mesh.n_nodes
    n_lining = int(np.asarray(grid.cell_data["lining"]).sum())
    assert n_lining == len(void_mesh.quad4)
    assert int(np.asarray(grid.cell_data["tunnel_core"]).sum()) == len(
        void_mesh.cell_sets["tunnel_core"])
    assert not list(tmp_path.glob(".mesh.vtu*"))  # no temporary left behind


def test_fe_only_and_shell_zone_and_short_tunnel(quick_raw):
    quick_raw["de_zone"]["enabled"] = False
    quick_raw["stages"].pop()  # a void needs spheres
    s = validate_scene(quick_raw)
    m = build_mesh(s)
    assert hex_volumes(m.nodes, m.hex8).sum() == pytest.approx(30 * 20 * 30, rel=1e-9)
    assert len(m.face_sets["de_boundary"]) == 0

    s = load_scene("tunnel_quick", [
        'de_zone={shape = "shell", thickness = 1.5, angles = [-60.0, 60.0], y = [9.0, 11.0], '
        'subzones = [{name = "a", radius_mean = 0.15}], '
        'particles = {kn = 1e8, ks_kn = 0.5, friction = 30.0, density = 2600.0}, '
        'interface = {kn = 1e8, ks_kn = 0.5, friction = 30.0}}',
        "stages[3].centre=[0.0, 10.0, -7.5]",
    ])
    m = build_mesh(s)
    assert (corner_jacobians(m.nodes, m.hex8)[0] > 0).all()
    assert abs(hex_volumes(m.nodes, m.hex8).sum() / fe_volume(s) - 1) < 0.005

    s = load_scene("tunnel_quick", ["tunnel.length=14.0"])
    m = build_mesh(s)
    core_y = m.nodes[m.hex8[m.cell_sets["tunnel_core"]]][:, :, 1]
    assert core_y.max() == pytest.approx(14.0)
    assert m.nodes[m.quad4][:, :, 1].max() == pytest.approx(14.0)


def test_beam_and_plate_meshes():
    beam = build_mesh(load_scene("beam_sphere"))
    assert beam.hex8.shape == (320, 8)
    assert hex_volumes(beam.nodes, beam.hex8).sum() == pytest.approx(10 * 0.5 * 0.5)
    assert len(beam.face_sets["top"]) == 20 * 4 and len(beam.face_sets["end_xmin"]) == 16
    plate = build_mesh(load_scene("plate_sphere"))
    assert plate.quad4.shape == (100, 4)
    assert len(plate.node_sets["boundary"]) == 40


def test_inverted_element_is_named():
    from geosim.mesh.structured import box_hex8

    m = box_hex8((2, 1, 1), (2.0, 1.0, 1.0))
    m.hex8[1] = m.hex8[1][[0, 3, 2, 1, 4, 7, 6, 5]]
    with pytest.raises(MeshError, match="element 1 has a non-positive Jacobian"):
        check_jacobians(m.nodes, m.hex8)
