"""The flipping algorithm (Dang & Meguid 2010): mirror the sample over its three axes into a
block of eight octants, tile the block over any box, trim to a region.

A sample occupies ``[0, L]³`` between frictionless walls. Its mirror image across the face
``x = L`` (``x ↦ 2L − x``) meets it face to face: every sphere that touched the wall now
touches its own image, with the same force (the wall was as stiff as an image, see
:mod:`geosim.packing.sample`), and no other pair overlaps because nothing crossed the wall.
Mirroring over x, y and z gives the eight octants of a block ``[0, 2L]³`` that is symmetric
about its mid-planes. Its opposite faces are both images of the same sample face, so two
blocks placed side by side by a translation of ``2L`` meet again mirror-to-mirror: the
tiled packing is an equilibrium of its own, with the sample's structure everywhere.

A sphere whose centre lies exactly on a face plane of the sample (a *seam sphere*,
:mod:`geosim.packing.seams`) is its own image across that plane: the block keeps one copy
of it, and of a sphere on a lower face (0) only the copy on the block's lower face, which
the next block's upper face shares.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from geosim.errors import PackingError

#: A sphere may cross a zone boundary by this fraction of its radius (the overlap bound).
OVERLAP_TOL = 0.005


@dataclass
class Packing:
    """Spheres of a packing.

    Attributes
    ----------
    position : float64 (n, 3), m
    radius : float64 (n,), m
    subzone : int32 (n,)
        Index of the radius class (sub-zone) each sphere belongs to.
    attrs : dict
        Generating parameters and measured figures (netCDF attributes).
    """

    position: np.ndarray
    radius: np.ndarray
    subzone: np.ndarray
    attrs: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.position = np.ascontiguousarray(self.position, dtype=np.float64).reshape(-1, 3)
        n = self.position.shape[0]
        self.radius = np.ascontiguousarray(self.radius, dtype=np.float64).reshape(n)
        self.subzone = np.ascontiguousarray(
            np.broadcast_to(np.asarray(self.subzone, dtype=np.int32), (n,)))

    @property
    def n(self) -> int:
        return int(self.radius.shape[0])

    def select(self, mask: np.ndarray) -> Packing:
        """The spheres where ``mask`` is true (attributes shared)."""
        return Packing(self.position[mask], self.radius[mask], self.subzone[mask],
                       dict(self.attrs))


def mirror_block(position: np.ndarray, radius: np.ndarray, edge: float):
    """The 2L block: the sample and its seven mirror images.

    Octant ``(a, b, c)`` ∈ {0, 1}³ maps each coordinate by ``x ↦ x`` (0) or ``x ↦ 2L − x``
    (1). A centre exactly on a face plane (coordinate 0 or L) is not copied by the flips
    of that axis: on ``L`` the image is the sphere itself, on 0 it is the next block's.

    Parameters
    ----------
    position : float64 (n, 3), m, inside ``[0, L]³``
    radius : float64 (n,), m
    edge : float, m
        Sample edge L.

    Returns
    -------
    position : float64 (m, 3), m, inside ``[0, 2L]³`` (m = 8n without seam spheres)
    radius : float64 (m,)
    octant : int8 (m,)
        ``4a + 2b + c``.
    """
    position = np.asarray(position, dtype=np.float64)
    n = position.shape[0]
    out = np.empty((8, n, 3))
    keep = np.empty((8, n), bool)
    on_face = (position == 0.0) | (position == edge)
    for k in range(8):
        flip = np.array([(k >> 2) & 1, (k >> 1) & 1, k & 1], dtype=bool)
        out[k] = np.where(flip, 2.0 * edge - position, position)
        keep[k] = ~np.any(on_face & flip, axis=1)
    octant = np.repeat(np.arange(8, dtype=np.int8), n)
    keep = keep.ravel()
    return (out.reshape(-1, 3)[keep], np.tile(np.asarray(radius, float), 8)[keep],
            octant[keep])


def tile(position: np.ndarray, radius: np.ndarray, edge: float, lo, hi, origin=None):
    """Cover the box ``[lo, hi]`` with translated copies of the 2L block.

    Parameters
    ----------
    position, radius, edge
        The *sample* (the block is built here).
    lo, hi : (3,) m
        Box to cover.
    origin : (3,) m, optional
        A corner of one block (block faces lie at ``origin + 2L·k``); default ``lo``.

    Returns
    -------
    position : float64 (m, 3); radius : float64 (m,)
        Every sphere whose centre lies within one radius of the box.
    """
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    if np.any(hi <= lo):
        raise PackingError(f"tiling box must have hi > lo, got lo={lo}, hi={hi}")
    origin = lo.copy() if origin is None else np.asarray(origin, float)
    period = 2.0 * edge
    bp, br, _ = mirror_block(position, radius, edge)
    k0, k1 = _block_range(lo, hi, origin, period)
    rmax = float(br.max())
    parts_p, parts_r = [], []
    for i in range(k0[0], k1[0]):
        for j in range(k0[1], k1[1]):
            for k in range(k0[2], k1[2]):
                p = bp + origin + period * np.array([i, j, k])
                keep = np.all((p >= lo - rmax) & (p <= hi + rmax), axis=1)
                parts_p.append(p[keep])
                parts_r.append(br[keep])
    return np.concatenate(parts_p), np.concatenate(parts_r)


def trim_box(position: np.ndarray, radius: np.ndarray, lo, hi, whole: bool = True):
    """Mask of the spheres inside ``[lo, hi]``.

    ``whole=True`` keeps a sphere only if all of it is inside (centre at least
    ``(1 − OVERLAP_TOL)·r`` from every face); ``False`` keeps it if its centre is inside.
    The tolerance keeps the spheres pressed against an aligned (mirror) face, which
    overlap it by the wall overlap of the sample.
    """
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    r = radius[:, None] if whole else 0.0
    tol = OVERLAP_TOL * radius[:, None] if whole else 0.0
    return np.all((position - r >= lo - tol) & (position + r <= hi + tol), axis=1)


def block_box(edge: float, lo, hi, origin=None):
    """The smallest box of whole 2L blocks (faces at ``origin + 2L·k``) covering [lo, hi]."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    origin = lo.copy() if origin is None else np.asarray(origin, float)
    period = 2.0 * edge
    k0, k1 = _block_range(lo, hi, origin, period)
    return origin + period * k0, origin + period * k1


def _block_range(lo: np.ndarray, hi: np.ndarray, origin: np.ndarray, period: float):
    """Indices ``k0 <= k < k1`` (int (3,) each) of the blocks that cover ``[lo, hi]``.

    A face within ``1e-9`` of a period of a block face counts as on it, so the box of
    whole blocks that :func:`block_box` returns is covered by its own blocks only, not
    also by the next ones through a rounding error (their spheres would lie outside the
    box, and the relaxation's walls on its faces would push them in).
    """
    k0 = np.floor((lo - origin) / period + 1e-9).astype(int)
    k1 = np.ceil((hi - origin) / period - 1e-9).astype(int)
    return k0, k1


def flip_box(sample, lo, hi, origin=None, whole: bool = True, seams: bool = True) -> Packing:
    """Tile ``sample`` (a :class:`~geosim.packing.sample.Sample`) over the box and trim it;
    ``seams``: with its seam spheres (:meth:`~geosim.packing.sample.Sample.flip_set`)."""
    p, r = tile(*sample.flip_set(seams), sample.edge, lo, hi, origin)
    keep = trim_box(p, r, lo, hi, whole)
    return Packing(p[keep], r[keep], 0, {"sample_edge": sample.edge,
                                          "sample_porosity": sample.porosity})
