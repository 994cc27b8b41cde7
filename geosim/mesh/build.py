"""One entry point from a scene to its finite-element mesh."""

from __future__ import annotations

import numpy as np

from geosim.geometry.gmsh_model import mesh_box, mesh_rectangle
from geosim.mesh.arrays import Mesh
from geosim.mesh.quality import orient_hexes
from geosim.mesh.tunnel import HEX_FACES, tunnel_mesh
from geosim.scene.model import AnyScene, BeamScene, PlateScene, TriaxialScene, TunnelScene


def boundary_faces(hexes: np.ndarray) -> np.ndarray:
    """Faces that belong to one hex only, ordered outward, (k, 4) int64."""
    faces = hexes[:, HEX_FACES].reshape(-1, 4)
    _, inverse, counts = np.unique(np.sort(faces, axis=1), axis=0, return_inverse=True,
                                   return_counts=True)
    return faces[counts[inverse.ravel()] == 1]


def beam_mesh(scene: BeamScene) -> Mesh:
    """The clamped beam: x in [0, L], y in [-b/2, b/2], z in [-h, 0] (top face at z = 0).

    Face sets ``end_xmin``, ``end_xmax`` (clamped), ``top`` (loaded), ``bottom``, ``sides``.
    """
    b = scene.beam
    raw = mesh_box((b.length, b.width, b.height), b.elements, (0.0, -b.width / 2, -b.height))
    hexes = orient_hexes(raw.nodes, raw.hexes)
    faces = boundary_faces(hexes)
    c = raw.nodes[faces].mean(axis=1)
    tol = 1e-9 * b.length
    sets = {
        "end_xmin": faces[np.abs(c[:, 0]) < tol],
        "end_xmax": faces[np.abs(c[:, 0] - b.length) < tol],
        "top": faces[np.abs(c[:, 2]) < tol],
        "bottom": faces[np.abs(c[:, 2] + b.height) < tol],
        "sides": faces[np.abs(np.abs(c[:, 1]) - b.width / 2) < tol],
    }
    return Mesh(nodes=raw.nodes, hex8=hexes, cell_sets={"beam": np.arange(len(hexes))},
                face_sets=sets, node_sets={k: np.unique(v) for k, v in sets.items()})


def plate_mesh(scene: PlateScene) -> Mesh:
    """The plate: quad4 shells in z = 0, x in [0, a], y in [0, b]; edge node sets."""
    p = scene.plate
    raw = mesh_rectangle(p.size, p.elements)
    quads = raw.quads["plate"]
    x = raw.nodes
    n = np.cross(x[quads[:, 1]] - x[quads[:, 0]], x[quads[:, 3]] - x[quads[:, 0]])
    quads[n[:, 2] < 0] = quads[n[:, 2] < 0][:, ::-1]  # normals up (+z)
    tol = 1e-9 * max(p.size)
    a, bb = p.size
    node_sets = {
        "edge_xmin": np.flatnonzero(np.abs(x[:, 0]) < tol),
        "edge_xmax": np.flatnonzero(np.abs(x[:, 0] - a) < tol),
        "edge_ymin": np.flatnonzero(np.abs(x[:, 1]) < tol),
        "edge_ymax": np.flatnonzero(np.abs(x[:, 1] - bb) < tol),
    }
    node_sets["boundary"] = np.unique(np.concatenate(list(node_sets.values())))
    return Mesh(nodes=x, quad4=quads, shell_sets={"plate": np.arange(len(quads))},
                node_sets=node_sets)


def build_mesh(scene: AnyScene) -> Mesh:
    """The finite-element mesh of any scene (empty for a triaxial scene: spheres only)."""
    if isinstance(scene, TunnelScene):
        return tunnel_mesh(scene)
    if isinstance(scene, BeamScene):
        return beam_mesh(scene)
    if isinstance(scene, PlateScene):
        return plate_mesh(scene)
    assert isinstance(scene, TriaxialScene)
    return Mesh(nodes=np.zeros((0, 3)))
