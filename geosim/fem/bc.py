"""Boundary conditions and loads by named set: what the relaxation applies each step.

All loads are nodal vectors assembled once (small strain: pressures act on the reference
faces). Prescribed displacements are targets held at the DOF; a displacement *path* is a
sequence of targets the driver (:func:`geosim.fem.relaxation.solve_path`) steps through.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from geosim.errors import ConfigError, MeshError
from geosim.fem.model import FEModel

_COMP = {"x": 0, "y": 1, "z": 2}
_GP2 = np.array([-1.0, 1.0]) / np.sqrt(3.0)


def _components(components: str, where: str) -> list[int]:
    comps = [c for c in components.lower() if c in _COMP]
    if not comps or len(comps) != len(components):
        raise ConfigError("components must be letters from 'xyz'", where, components)
    return [_COMP[c] for c in comps]


@dataclass
class BoundaryConditions:
    """Constraints and loads on the FE DOFs.

    Attributes
    ----------
    fixed : (n_nodes, 3) bool
        Translational DOFs with a prescribed value (fixed, roller, displacement).
    u_presc : (n_nodes, 3) float64, m
        Prescribed values (used where ``fixed``).
    f_ext : (n_nodes, 3) float64, N
        External nodal forces (pressure, tractions, point loads, gravity).
    rot_fixed : (n_rot, 3) bool
    rot_presc : (n_rot, 3) float64, rad
    m_ext : (n_rot, 3) float64, N m
    """

    model: FEModel
    fixed: np.ndarray
    u_presc: np.ndarray
    f_ext: np.ndarray
    rot_fixed: np.ndarray
    rot_presc: np.ndarray
    m_ext: np.ndarray

    @classmethod
    def empty(cls, model: FEModel) -> BoundaryConditions:
        n, r = model.n_nodes, model.n_rot
        return cls(model, np.zeros((n, 3), bool), np.zeros((n, 3)), np.zeros((n, 3)),
                   np.zeros((r, 3), bool), np.zeros((r, 3)), np.zeros((r, 3)))

    # ----- node selection
    def nodes(self, where: str | np.ndarray) -> np.ndarray:
        """Node ids of a named set (node set, else face/cell/shell set) or an index array.

        Raises MeshError when the name is unknown or the set names no nodes.
        """
        mesh = self.model.mesh
        if isinstance(where, str):
            for kind in ("node", "face", "cell", "shell"):
                if where in getattr(mesh, f"{kind}_sets"):
                    return mesh.nodes_of(kind, where)
            return mesh.nodes_of("node", where)  # raises with the list of names
        ids = np.unique(np.asarray(where, np.int64))
        if ids.size == 0:
            raise MeshError("boundary node selection names no nodes")
        if ids.min() < 0 or ids.max() >= mesh.n_nodes:
            raise MeshError(f"boundary node index out of range [0, {mesh.n_nodes})")
        return ids

    # ----- constraints
    def fix(self, where: str | np.ndarray, components: str = "xyz") -> BoundaryConditions:
        """Zero displacement in the given components (``"xyz"`` fixed, ``"x"`` a roller)."""
        return self.displace(where, components, 0.0)

    def displace(self, where: str | np.ndarray, components: str, value: float) -> BoundaryConditions:
        """Prescribe displacement ``value`` (m) in ``components`` on a node set."""
        ids = self.nodes(where)
        for c in _components(components, "components"):
            self.fixed[ids, c] = True
            self.u_presc[ids, c] = value
        return self

    def fix_rotation(self, where: str | np.ndarray, components: str = "xyz") -> BoundaryConditions:
        """Zero rotation (global components) on shell nodes of a node set."""
        ids = self.nodes(where)
        r = self.model.rot_index[ids]
        if np.any(r < 0):
            raise MeshError("fix_rotation: set contains nodes without rotations (no shell)")
        for c in _components(components, "components"):
            self.rot_fixed[r, c] = True
            self.rot_presc[r, c] = 0.0
        return self

    # ----- loads
    def point_load(self, where: str | np.ndarray, force: tuple[float, float, float],
                   total: bool = True) -> BoundaryConditions:
        """Nodal force (N); ``total`` splits it equally over the nodes of the set."""
        ids = self.nodes(where)
        f = np.asarray(force, float) / (len(ids) if total else 1.0)
        np.add.at(self.f_ext, ids, f)
        return self

    def traction(self, face_set: str | np.ndarray,
                 fn: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> BoundaryConditions:
        """Consistent nodal forces of a surface traction t(x, n) (Pa) on quad faces.

        ``fn(points (k, 3), unit_normals (k, 3)) -> (k, 3)`` is evaluated at the 2x2 Gauss
        points of each face; f_a = int N_a t dA.
        """
        faces = self._faces(face_set)
        x = self.model.mesh.nodes[faces]  # (k, 4, 3)
        for s in _GP2:
            for t in _GP2:
                n = 0.25 * np.array([(1 - s) * (1 - t), (1 + s) * (1 - t), (1 + s) * (1 + t),
                                     (1 - s) * (1 + t)])
                ds = 0.25 * np.array([-(1 - t), (1 - t), (1 + t), -(1 + t)])
                dt = 0.25 * np.array([-(1 - s), -(1 + s), (1 + s), (1 - s)])
                p = np.einsum("a,kai->ki", n, x)
                a = np.cross(np.einsum("a,kai->ki", ds, x), np.einsum("a,kai->ki", dt, x))
                da = np.linalg.norm(a, axis=1)
                tr = np.asarray(fn(p, a / da[:, None]), float)
                for k in range(4):
                    np.add.at(self.f_ext, faces[:, k], n[k] * tr * da[:, None])
        return self

    def pressure(self, face_set: str | np.ndarray, p: float) -> BoundaryConditions:
        """Normal pressure p (Pa, positive pushing into the body) on outward-oriented faces."""
        return self.traction(face_set, lambda pts, nrm: -p * nrm)

    def gravity(self, g: tuple[float, float, float] = (0.0, 0.0, -9.81)) -> BoundaryConditions:
        """Body force rho g on active elements (hex: rho int N_a dV; shells: rho t A / 4)."""
        m = self.model
        gv = np.asarray(g, float)
        rho = m.materials.rho
        if m.hex.n:
            act = m.hex_active
            w = (rho[m.hex.mat][act, None] * m.hex.lumped[act])  # (k, 8)
            np.add.at(self.f_ext, m.hex.conn[act], w[:, :, None] * gv)
        if m.shell.n:
            s, act = m.shell, m.shell_active
            w = rho[s.mat][act] * s.thick[act] * s.area[act] / 4.0
            np.add.at(self.f_ext, s.conn[act], np.repeat(w[:, None], 4, 1)[:, :, None] * gv)
        return self

    def _faces(self, face_set: str | np.ndarray) -> np.ndarray:
        if isinstance(face_set, str):
            return self.model.mesh.require("face", face_set)
        f = np.asarray(face_set, np.int64).reshape(-1, 4)
        if f.size == 0:
            raise MeshError("face selection names no faces")
        return f
