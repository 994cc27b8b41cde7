"""Lining forces from shell stress resultants: thrust, shear and bending moment.

For each shell of the lining, with centroid c, the outward radial unit vector r̂ (from the
tunnel axis), the axial ŷ and the hoop tangent t̂ = ŷ × r̂ (pointing from the crown towards
+x, i.e. the direction of increasing angle):

- thrust  T = −t̂·N·t̂ (N/m), positive in compression;
- moment  M = s · t̂·M·t̂ (N·m/m), positive when the inner face is in tension, where
  s = +1 when the shell normal e3 points towards the axis and −1 otherwise (the
  resultant M = ∫ z σ dz is positive when the fibres at +z, along e3, are in tension);
- shear   V = s · Q·t̂ (N/m), the transverse shear on the section normal to the hoop.

N, M are the in-plane tensors Σ N_ab e_a ⊗ e_b in the element frame (rows e1, e2, e3).
Angles are measured from the crown (0°) through the spring line at +x (90°) to the invert
(180°) and on to 360°.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LiningGeometry:
    """Where each lining shell sits: its angle round the tunnel and its axial position."""

    angle_deg: np.ndarray  # (s,) degrees from the crown, in [0, 360)
    y: np.ndarray  # (s,) m
    hoop: np.ndarray  # (s, 3) unit hoop tangent
    radial: np.ndarray  # (s, 3) unit outward radial vector


def lining_geometry(nodes: np.ndarray, quads: np.ndarray, axis_z: float) -> LiningGeometry:
    """Angles, axial positions and local directions of the lining shells."""
    c = nodes[quads].mean(axis=1)
    radial = np.column_stack([c[:, 0], np.zeros(len(c)), c[:, 2] - axis_z])
    radial /= np.linalg.norm(radial, axis=1)[:, None]
    hoop = np.cross(np.array([0.0, 1.0, 0.0]), radial)
    angle = np.degrees(np.arctan2(c[:, 0], c[:, 2] - axis_z)) % 360.0
    return LiningGeometry(angle, c[:, 1].copy(), hoop, radial)


def _in_plane(tensor3: np.ndarray, frame: np.ndarray, t: np.ndarray) -> np.ndarray:
    """t·A·t for A = [[xx, xy], [xy, yy]] in the frame's e1, e2 (tensor3 = (xx, yy, xy))."""
    a1 = np.einsum("si,si->s", frame[:, 0, :], t)
    a2 = np.einsum("si,si->s", frame[:, 1, :], t)
    xx, yy, xy = tensor3[:, 0], tensor3[:, 1], tensor3[:, 2]
    return xx * a1 * a1 + yy * a2 * a2 + 2.0 * xy * a1 * a2


def element_forces(geom: LiningGeometry, N: np.ndarray, M: np.ndarray, Q: np.ndarray,
                   frame: np.ndarray) -> dict[str, np.ndarray]:
    """Thrust, shear and moment per lining shell (see the module docstring for signs).

    Parameters
    ----------
    N : (s, 3) N/m, membrane resultants (xx, yy, xy) in the element frame
    M : (s, 3) N m/m, moment resultants ∫ z σ dz (xx, yy, xy)
    Q : (s, 2) N/m, transverse shear (xz, yz)
    frame : (s, 3, 3) rows e1, e2, e3 of each element's frame
    """
    s = np.where(np.einsum("si,si->s", frame[:, 2, :], geom.radial) < 0, 1.0, -1.0)
    thrust = -_in_plane(N, frame, geom.hoop)
    moment = s * _in_plane(M, frame, geom.hoop)
    q1 = np.einsum("si,si->s", frame[:, 0, :], geom.hoop)
    q2 = np.einsum("si,si->s", frame[:, 1, :], geom.hoop)
    shear = s * (Q[:, 0] * q1 + Q[:, 1] * q2)
    return {"thrust": thrust, "moment": moment, "shear": shear}


def to_grid(geom: LiningGeometry, values: np.ndarray, sections: np.ndarray,
            angles: np.ndarray) -> np.ndarray:
    """Resample per-shell values onto a (section, angle) grid.

    Each section takes the ring of shells whose axial position is nearest to it; round the
    ring the values are interpolated linearly and periodically in angle between the shell
    centroids.

    Returns
    -------
    (n_section, n_angle) float64
    """
    out = np.full((len(sections), len(angles)), np.nan)
    # a ring's centroids share their y only to the mesh's accuracy: a model resumed on a
    # mesh moved by the initial settlement has them microns apart, and a ring taken as the
    # shells at exactly one y was then one shell, its value copied all the way round
    tol = 1e-4 * max(float(np.ptp(geom.y)), 1.0)
    for i, y in enumerate(sections):
        ring_y = geom.y[np.argmin(np.abs(geom.y - y))]
        ring = np.flatnonzero(np.abs(geom.y - ring_y) < tol)
        order = np.argsort(geom.angle_deg[ring])
        a = geom.angle_deg[ring][order]
        v = values[ring][order]
        out[i] = np.interp(angles, a, v, period=360.0)
    return out
