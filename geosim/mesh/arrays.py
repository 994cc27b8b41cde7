"""The mesh as plain numpy arrays: what every solver in geosim reads.

Node ordering of a hex8 follows gmsh and VTK: the bottom face 0-1-2-3 counter-clockwise seen
from outside... precisely, seen from +zeta looking down, the bottom face is 0-1-2-3 in
counter-clockwise order and the top face 4-5-6-7 lies above it (node 4 above node 0).
A quad4 is counter-clockwise about its outward (or upward) normal.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from geosim.errors import MeshError

FLOAT = np.float64
INDEX = np.int64


def _index_array(a, width: int | None, name: str) -> np.ndarray:
    a = np.ascontiguousarray(np.asarray(a, dtype=INDEX))
    if width is None:
        a = a.reshape(-1)
    elif a.size == 0:
        a = a.reshape(0, width)
    elif a.ndim != 2 or a.shape[1] != width:
        raise MeshError(f"{name}: expected shape (n, {width}), got {a.shape}")
    return a


@dataclass
class Mesh:
    """A finite-element mesh of hexahedra and shell quads with named sets.

    Attributes
    ----------
    nodes : (n_nodes, 3) float64, m
        Node coordinates.
    hex8 : (n_hex, 8) int64
        Solid elements, gmsh/VTK node order.
    quad4 : (n_quad, 4) int64
        Shell elements (e.g. the tunnel lining, a plate).
    cell_sets : dict[str, (k,) int64]
        Named subsets of ``hex8`` (rows), e.g. ``soil``, ``tunnel_core``.
    shell_sets : dict[str, (k,) int64]
        Named subsets of ``quad4`` (rows), e.g. ``lining``.
    face_sets : dict[str, (k, 4) int64]
        Named boundary faces given by their four nodes, ordered so that the right-hand
        normal points out of the meshed solid, e.g. ``ground_surface``, ``de_boundary``.
    node_sets : dict[str, (k,) int64]
        Named node subsets, e.g. ``bottom``, ``tunnel_wall``.
    """

    nodes: np.ndarray
    hex8: np.ndarray = field(default_factory=lambda: np.zeros((0, 8), INDEX))
    quad4: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), INDEX))
    cell_sets: dict[str, np.ndarray] = field(default_factory=dict)
    shell_sets: dict[str, np.ndarray] = field(default_factory=dict)
    face_sets: dict[str, np.ndarray] = field(default_factory=dict)
    node_sets: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.nodes = np.ascontiguousarray(np.asarray(self.nodes, dtype=FLOAT))
        if self.nodes.ndim != 2 or self.nodes.shape[1] != 3:
            raise MeshError(f"nodes: expected shape (n, 3), got {self.nodes.shape}")
        self.hex8 = _index_array(self.hex8, 8, "hex8")
        self.quad4 = _index_array(self.quad4, 4, "quad4")
        self.cell_sets = {k: _index_array(v, None, f"cell_sets[{k}]") for k, v in self.cell_sets.items()}
        self.shell_sets = {
            k: _index_array(v, None, f"shell_sets[{k}]") for k, v in self.shell_sets.items()
        }
        self.face_sets = {k: _index_array(v, 4, f"face_sets[{k}]") for k, v in self.face_sets.items()}
        self.node_sets = {k: _index_array(v, None, f"node_sets[{k}]") for k, v in self.node_sets.items()}
        n = len(self.nodes)
        for name, conn in (("hex8", self.hex8), ("quad4", self.quad4)):
            if conn.size and (conn.min() < 0 or conn.max() >= n):
                raise MeshError(f"{name}: node index out of range [0, {n})")

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    def require(self, kind: str, name: str) -> np.ndarray:
        """Return the named set of ``kind`` (``cell``, ``shell``, ``face``, ``node``).

        Raises
        ------
        MeshError
            If the mesh has no such set or the set is empty; the message lists those it has.
        """
        sets = getattr(self, f"{kind}_sets")
        if name not in sets:
            have = ", ".join(sorted(sets)) or "none"
            raise MeshError(f"mesh has no {kind} set {name!r} (it has: {have})")
        if sets[name].size == 0:
            raise MeshError(f"{kind} set {name!r} names no {kind}s")
        return sets[name]

    def nodes_of(self, kind: str, name: str) -> np.ndarray:
        """Sorted unique node indices of a named set of any kind."""
        s = self.require(kind, name)
        if kind == "node":
            return np.unique(s)
        conn = {"cell": self.hex8, "shell": self.quad4}.get(kind)
        return np.unique(conn[s] if conn is not None else s)
