"""Facets from FE surfaces (eq. 29), nodal normals (eq. 39), activation, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from geosim.errors import MeshError
from geosim.interface import build_facets, facets_from_mesh
from geosim.interface._geometry import facet_normal
from geosim.mesh.arrays import Mesh
from geosim.mesh.structured import box_hex8, rect_quad4


def _unit_normals(fac):
    return np.array([facet_normal(fac.x, *t)[:3] for t in fac.tri])


def test_hex_face_set_becomes_four_outward_facets_per_quad():
    mesh = box_hex8((2, 3, 2), (2.0, 3.0, 1.0))
    fac = facets_from_mesh(mesh, face_sets=("zmax", "xmin"))
    n_q = len(mesh.face_sets["zmax"]) + len(mesh.face_sets["xmin"])
    assert fac.n_facets == 4 * n_q and fac.quads.shape == (n_q, 4)
    n = _unit_normals(fac)
    top = np.repeat(np.arange(n_q) < len(mesh.face_sets["zmax"]), 4)
    np.testing.assert_allclose(n[top], np.tile([0, 0, 1.0], (top.sum(), 1)), atol=1e-15)
    np.testing.assert_allclose(n[~top], np.tile([-1.0, 0, 0], ((~top).sum(), 1)), atol=1e-15)
    # every quad facet has the centre node as node 0; the centre is the quad's mean (eq. 29)
    assert np.all(fac.tri[:, 0] == fac.n_loc + fac.facet_quad)
    np.testing.assert_allclose(fac.x[fac.n_loc:], fac.x[fac.quads].mean(axis=1))
    # owners are the hexes carrying the faces
    own = fac.facet_owner[::4]
    for q, h in zip(fac.node_ids[fac.quads], own, strict=True):
        assert set(q) <= set(mesh.hex8[h])


def test_update_follows_the_fe_nodes_without_reallocating():
    mesh = rect_quad4((3, 2), (3.0, 2.0))
    fac = facets_from_mesh(mesh, shell_sets=("all",))
    rng = np.random.default_rng(0)
    x = mesh.nodes + 0.05 * rng.normal(size=mesh.nodes.shape)
    v = rng.normal(size=mesh.nodes.shape)
    buffers = (fac.x, fac.v, fac.normal)
    fac.update(x, v)
    assert all(a is b for a, b in zip(buffers, (fac.x, fac.v, fac.normal), strict=True))
    loc = fac.node_ids
    np.testing.assert_array_equal(fac.x[: fac.n_loc], x[loc])
    np.testing.assert_allclose(fac.x[fac.n_loc:], x[loc[fac.quads]].mean(axis=1))
    np.testing.assert_allclose(fac.v[fac.n_loc:], v[loc[fac.quads]].mean(axis=1))
    # eq. 39: FE node normal = normalised sum of attached unit facet normals; centre node =
    # normalised mean of its quad's nodal normals
    n = _unit_normals(fac)
    for i in range(fac.n_loc):
        s = n[np.any(fac.tri == i, axis=1)].sum(axis=0)
        np.testing.assert_allclose(fac.normal[i], s / np.linalg.norm(s), atol=1e-14)
    m = fac.normal[fac.quads].mean(axis=1)
    np.testing.assert_allclose(fac.normal[fac.n_loc:], m / np.linalg.norm(m, axis=1)[:, None],
                               atol=1e-14)


def test_activation_follows_elements_and_valences():
    mesh = box_hex8((2, 2, 1), (2.0, 2.0, 1.0))
    fac = facets_from_mesh(mesh, face_sets=("zmax",))
    corner = fac.node_ids.tolist().index(int(mesh.face_sets["zmax"][0][2]))
    assert fac.node_valence.max() == 8  # the middle node of 2 × 2 quads
    hex_active = np.ones(len(mesh.hex8), bool)
    hex_active[0] = False
    fac.set_activation(hex_active=hex_active)
    off = fac.facet_owner == 0
    assert not fac.active[off].any() and fac.active[~off].all()
    assert np.all(np.bincount(fac.tri[fac.active].ravel(), minlength=fac.n_ext)
                  == fac.node_valence)
    assert fac.node_valence[corner] <= 8
    # interior edges of active facets have two facets, boundary edges one
    assert set(np.unique(fac.edge_valence)) <= {0, 1, 2}


def test_flipped_shells_face_the_other_way():
    mesh = rect_quad4((1, 1), (1.0, 1.0))
    up = _unit_normals(facets_from_mesh(mesh, shell_sets=("all",)))
    down = _unit_normals(facets_from_mesh(mesh, shell_sets=("all",), flip_shells=True))
    np.testing.assert_allclose(up, -down, atol=1e-15)


def test_bad_input_names_the_problem():
    mesh = box_hex8((1, 1, 1), (1.0, 1.0, 1.0))
    with pytest.raises(MeshError, match="no face set 'de_boundary'"):
        facets_from_mesh(mesh, face_sets=("de_boundary",))
    bad = Mesh(nodes=mesh.nodes, hex8=mesh.hex8, face_sets={"f": [[0, 1, 7, 6]]})
    with pytest.raises(MeshError, match=r"face_sets\[f\]\[0\].*no hex8 face"):
        facets_from_mesh(bad, face_sets=("f",))
    with pytest.raises(MeshError, match="degenerate"):
        build_facets([[0, 1, 1, 2]])
    with pytest.raises(MeshError, match="at least one"):
        facets_from_mesh(mesh)
