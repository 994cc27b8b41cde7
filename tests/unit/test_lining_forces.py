"""Lining forces from shell resultants: frame-independent, signed as documented, gridded."""

from __future__ import annotations

import numpy as np
import pytest

from geosim.mesh.build import build_mesh
from geosim.results.lining import element_forces, lining_geometry, to_grid
from geosim.scene.load import load_scene


@pytest.fixture(scope="module")
def lining():
    mesh = build_mesh(load_scene("tunnel_quick"))
    return mesh.nodes, mesh.quad4


def _frames(geom, rng, normal_inward: bool):
    """Element frames with e3 along +-r and e1 at a random angle in the shell's plane."""
    n = len(geom.angle_deg)
    e3 = -geom.radial if normal_inward else geom.radial
    alpha = rng.uniform(0, 2 * np.pi, n)
    axial = np.tile([0.0, 1.0, 0.0], (n, 1))
    e1 = np.cos(alpha)[:, None] * geom.hoop + np.sin(alpha)[:, None] * axial
    e2 = np.cross(e3, e1)
    return np.stack([e1, e2, e3], axis=1), alpha


@pytest.mark.parametrize("inward", [True, False])
def test_recovers_hoop_forces_in_any_frame(lining, inward):
    nodes, quads = lining
    geom = lining_geometry(nodes, quads, axis_z=-10.0)
    rng = np.random.default_rng(3)
    frame, _ = _frames(geom, rng, inward)
    phi = np.radians(geom.angle_deg)
    t_true = 200e3 + 50e3 * np.cos(2 * phi)
    m_true = 13e3 * np.cos(2 * phi)
    v_true = 5e3 * np.sin(2 * phi)
    # Build global tensors: N = -T h h + n_yy y y; rotate into each element frame.
    y = np.array([0.0, 1.0, 0.0])
    h = geom.hoop
    Nglob = -t_true[:, None, None] * np.einsum("si,sj->sij", h, h) + 30e3 * np.outer(y, y)
    sign = 1.0 if inward else -1.0  # M = int z sigma dz with z along e3
    Mglob = sign * m_true[:, None, None] * np.einsum("si,sj->sij", h, h)
    e1, e2 = frame[:, 0], frame[:, 1]

    def comp(T, a, b):
        return np.einsum("si,sij,sj->s", a, T, b)

    N = np.column_stack([comp(Nglob, e1, e1), comp(Nglob, e2, e2), comp(Nglob, e1, e2)])
    M = np.column_stack([comp(Mglob, e1, e1), comp(Mglob, e2, e2), comp(Mglob, e1, e2)])
    qvec = sign * v_true[:, None] * h
    Q = np.column_stack([np.einsum("si,si->s", qvec, e1), np.einsum("si,si->s", qvec, e2)])
    f = element_forces(geom, N, M, Q, frame)
    assert np.allclose(f["thrust"], t_true, rtol=1e-12)
    assert np.allclose(f["moment"], m_true, atol=1e-9)
    assert np.allclose(f["shear"], v_true, atol=1e-9)


def test_angles_run_from_the_crown_through_plus_x(lining):
    nodes, quads = lining
    geom = lining_geometry(nodes, quads, axis_z=-10.0)
    c = nodes[quads].mean(axis=1)
    near_crown = geom.angle_deg < 10
    assert (c[near_crown, 2] > -8.2).all()
    spring = np.abs(geom.angle_deg - 90) < 10
    assert (c[spring, 0] > 1.8).all()
    assert (geom.angle_deg >= 0).all() and (geom.angle_deg < 360).all()


def test_grid_interpolates_a_smooth_field(lining):
    nodes, quads = lining
    geom = lining_geometry(nodes, quads, axis_z=-10.0)
    values = np.cos(2 * np.radians(geom.angle_deg)) + 0.01 * geom.y
    sections = np.array([1.0, 10.0, 19.0])
    angles = np.arange(0.0, 360.0, 5.0)
    grid = to_grid(geom, values, sections, angles)
    exact = np.cos(2 * np.radians(angles))[None, :] + 0.01 * sections[:, None]
    # 16 shells round the ring: linear interpolation of cos 2phi over 22.5 degrees errs by
    # at most h^2 |f''| / 8 = 0.077; the nearest ring is within 0.14 m of each section.
    assert np.abs(grid - exact).max() < 0.077 + 0.01 * 0.14 + 1e-3


def test_grid_takes_whole_rings_on_a_mesh_moved_by_microns(lining):
    """A coupled run moves its mesh's reference by the initial settlement: the nodes of one
    ring then sit microns apart along the axis. Each section must still take its whole
    ring (once it took one shell and copied its value all round)."""
    nodes, quads = lining
    rng = np.random.default_rng(3)
    moved = nodes + rng.normal(0.0, 5e-6, nodes.shape)
    geom = lining_geometry(moved, quads, axis_z=-10.0)
    values = np.cos(2 * np.radians(geom.angle_deg))
    grid = to_grid(geom, values, np.array([10.0]), np.array([0.0, 90.0, 180.0, 270.0]))
    np.testing.assert_allclose(grid[0], [1.0, -1.0, 1.0, -1.0], atol=0.08)
