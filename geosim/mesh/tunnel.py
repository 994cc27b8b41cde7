"""The tunnel mesh: the gmsh cross-section swept along y into 8-node hexahedra.

Named sets (the physical groups of the model):

- cells: ``soil``, ``tunnel_core`` (the DE zone's hexahedra are not kept: spheres fill it);
- faces: ``ground_surface``, ``bottom``, ``side_xmin``, ``side_xmax``, ``side_ymin``,
  ``side_ymax`` (outward), ``tunnel_wall`` (towards the axis), ``de_boundary`` (faces
  between the DE zone and the finite elements, normals pointing into the DE zone);
- shells: ``lining``, quad4 on the tunnel wall sharing its nodes with the soil;
- nodes: the nodes of each face set.
"""

from __future__ import annotations

import numpy as np

from geosim.errors import MeshError
from geosim.geometry.gmsh_model import Section, mesh_section
from geosim.geometry.layout import axial_segments
from geosim.mesh.arrays import Mesh
from geosim.mesh.quality import orient_hexes
from geosim.scene.model import TunnelScene

HEX_FACES = np.array(
    [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [0, 4, 7, 3], [1, 2, 6, 5]]
)
SOIL, CORE, DE = 0, 1, 2  # hex groups after the sweep


def sweep(section: Section, scene: TunnelScene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sweep the section along y through the axial segments of ``scene``.

    Returns nodes (n, 3), hexes (e, 8) and each hex's group (SOIL, CORE or DE).
    """
    segments = axial_segments(scene)
    ys = [0.0]
    groups_per_layer = []
    for seg in segments:
        for h in seg.layers:
            ys.append(ys[-1] + h)
            reg = section.region
            core = (reg == 1) & seg.core_is_tunnel
            de = (reg == 2) & seg.zone_is_de
            groups_per_layer.append(np.where(core, CORE, np.where(de, DE, SOIL)))
    ys[-1] = scene.domain.length
    ys = np.asarray(ys)
    n2 = len(section.nodes)
    nodes = np.empty(((len(ys)) * n2, 3))
    for k, y in enumerate(ys):
        nodes[k * n2:(k + 1) * n2, 0] = section.nodes[:, 0]
        nodes[k * n2:(k + 1) * n2, 1] = y
        nodes[k * n2:(k + 1) * n2, 2] = section.nodes[:, 1]
    q = section.quads
    hexes = np.concatenate([np.hstack([q + k * n2, q + (k + 1) * n2]) for k in range(len(ys) - 1)])
    groups = np.concatenate(groups_per_layer)
    return nodes, orient_hexes(nodes, hexes), groups


def _classify_faces(nodes, hexes, groups, scene: TunnelScene) -> dict[str, np.ndarray]:
    """Face sets from the hexes' faces and their owners' groups (see the module docstring)."""
    faces = hexes[:, HEX_FACES].reshape(-1, 4)
    owner = np.repeat(np.arange(len(hexes)), 6)
    keys = np.sort(faces, axis=1)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    g = groups[owner]
    fe = g != DE
    once = counts[inverse] == 1
    sets: dict[str, list] = {}
    # Outer boundary faces of the finite elements, by position.
    d = scene.domain
    c = nodes[faces].mean(axis=1)
    tol = 1e-6 * max(d.width, d.length, d.depth)
    outer = once & fe
    for name, hit in (
        ("ground_surface", np.abs(c[:, 2]) < tol),
        ("bottom", np.abs(c[:, 2] + d.depth) < tol),
        ("side_xmin", np.abs(c[:, 0] + d.width / 2) < tol),
        ("side_xmax", np.abs(c[:, 0] - d.width / 2) < tol),
        ("side_ymin", np.abs(c[:, 1]) < tol),
        ("side_ymax", np.abs(c[:, 1] - d.length) < tol),
    ):
        sets[name] = faces[outer & hit]
    # Interior faces: pair each face with the other owner's group.
    order = np.argsort(inverse, kind="stable")
    pairs = order[counts[inverse[order]] == 2].reshape(-1, 2)
    ga, gb = g[pairs[:, 0]], g[pairs[:, 1]]
    # Keep the FE owner's copy (outward from the finite element).
    fe_side = np.where(gb == DE, pairs[:, 0], np.where(ga == DE, pairs[:, 1], pairs[:, 0]))
    lo, hi = np.minimum(ga, gb), np.maximum(ga, gb)
    wall = ((lo == SOIL) & (hi == CORE)) | ((lo == CORE) & (hi == DE))
    de_b = (hi == DE) & (lo != DE)
    sets["de_boundary"] = faces[fe_side[de_b]]
    sets["tunnel_wall"] = _towards_axis(nodes, faces[fe_side[wall]], -scene.tunnel.axis_depth)
    return sets


def _towards_axis(nodes: np.ndarray, quads: np.ndarray, zc: float) -> np.ndarray:
    x = nodes[quads]
    n = np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1])
    c = x.mean(axis=1)
    radial = np.column_stack([c[:, 0], np.zeros(len(c)), c[:, 2] - zc])
    flip = np.einsum("ij,ij->i", n, radial) > 0
    quads = quads.copy()
    quads[flip] = quads[flip][:, ::-1]
    return quads


def tunnel_mesh(scene: TunnelScene, section: Section | None = None) -> Mesh:
    """Build the finite-element mesh of a tunnel scene (see the module docstring)."""
    if section is None:
        section = mesh_section(scene)
    nodes, hexes, groups = sweep(section, scene)
    face_sets = _classify_faces(nodes, hexes, groups, scene)
    if len(face_sets["tunnel_wall"]) == 0:
        raise MeshError("the tunnel mesh has no tunnel wall faces")
    # Keep the finite elements only and renumber their nodes.
    fe = groups != DE
    used = np.zeros(len(nodes), bool)
    used[hexes[fe].ravel()] = True
    new = np.full(len(nodes), -1, np.int64)
    new[used] = np.arange(int(used.sum()))
    face_sets = {k: new[v] for k, v in face_sets.items()}
    fe_groups = groups[fe]
    lining = face_sets["tunnel_wall"].copy()
    return Mesh(
        nodes=nodes[used],
        hex8=new[hexes[fe]],
        quad4=lining,
        cell_sets={
            "soil": np.flatnonzero(fe_groups == SOIL),
            "tunnel_core": np.flatnonzero(fe_groups == CORE),
        },
        shell_sets={"lining": np.arange(len(lining))},
        face_sets=face_sets,
        node_sets={k: np.unique(v) for k, v in face_sets.items()},
    )
