"""Mesh quality: Jacobians at the corners of hex8 elements, volumes, orientation."""

from __future__ import annotations

import numpy as np

from geosim.errors import MeshError

# For each corner of a hex8 (gmsh/VTK order), its three edge neighbours in right-handed order.
_CORNER_EDGES = np.array(
    [[1, 3, 4], [2, 0, 5], [3, 1, 6], [0, 2, 7], [7, 5, 0], [4, 6, 1], [5, 7, 2], [6, 4, 3]]
)
_GAUSS = np.array([-1.0, 1.0]) / np.sqrt(3.0)
_NAT = np.array(
    [[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
     [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=np.float64
)


def corner_jacobians(nodes: np.ndarray, hexes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Jacobian determinants and scaled Jacobians at the eight corners of each hex.

    Returns
    -------
    det : (n_hex, 8) float64, m^3
        det[e1, e2, e3] of the three edge vectors leaving each corner.
    scaled : (n_hex, 8) float64
        det / (|e1| |e2| |e3|), 1 for a perfect cube, <= 0 for an inverted corner.
    """
    x = nodes[hexes]  # (n, 8, 3)
    e = x[:, _CORNER_EDGES, :] - x[:, :, None, :]  # (n, 8, 3 edges, 3)
    det = np.einsum("nci,nci->nc", np.cross(e[:, :, 0], e[:, :, 1]), e[:, :, 2])
    lengths = np.linalg.norm(e, axis=3).prod(axis=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        scaled = np.where(lengths > 0, det / lengths, -1.0)
    return det, scaled


def hex_volumes(nodes: np.ndarray, hexes: np.ndarray) -> np.ndarray:
    """Exact volumes of trilinear hexahedra (2x2x2 Gauss quadrature of det J), m^3."""
    x = nodes[hexes]
    vol = np.zeros(len(hexes))
    for a in _GAUSS:
        for b in _GAUSS:
            for c in _GAUSS:
                # dN/dxi at (a, b, c) for the eight nodes.
                xi, eta, zeta = _NAT[:, 0], _NAT[:, 1], _NAT[:, 2]
                dn = np.stack(
                    [
                        xi * (1 + eta * b) * (1 + zeta * c),
                        eta * (1 + xi * a) * (1 + zeta * c),
                        zeta * (1 + xi * a) * (1 + eta * b),
                    ],
                    axis=1,
                ) / 8.0
                jac = np.einsum("nki,kj->nij", x, dn)
                vol += np.linalg.det(jac)
    return vol


def orient_hexes(nodes: np.ndarray, hexes: np.ndarray) -> np.ndarray:
    """Reorder inverted hexes (negative volume, mirrored node order) in place; return them."""
    vol = hex_volumes(nodes, hexes)
    bad = vol < 0
    if bad.any():
        hexes[bad] = hexes[bad][:, [0, 3, 2, 1, 4, 7, 6, 5]]
    return hexes


def check_jacobians(nodes: np.ndarray, hexes: np.ndarray) -> float:
    """Return the minimum scaled Jacobian; raise MeshError if any corner is not positive."""
    if len(hexes) == 0:
        return 1.0
    det, scaled = corner_jacobians(nodes, hexes)
    worst = np.unravel_index(np.argmin(det), det.shape)
    if det[worst] <= 0:
        raise MeshError(
            f"element {worst[0]} has a non-positive Jacobian at corner {worst[1]} "
            f"(det = {det[worst]:.3g} m^3)"
        )
    return float(scaled.min())
