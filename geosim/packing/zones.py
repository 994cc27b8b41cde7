"""The DE zone of a tunnel scene as a region of space, and its graded packing.

Regions answer one question, ``contains(position, radius)``: is the whole sphere inside?
(:data:`~geosim.packing.flip.OVERLAP_TOL` of its radius may cross the boundary.)

* :class:`BoxRegion` — an axis-aligned box;
* :class:`TunnelBoxRegion` — a box minus the tunnel core, the cylinder
  ``x² + (z − z_c)² < R²`` along y (``DEZoneBox``);
* :class:`ShellRegion` — the annular sector ``R ≤ ρ ≤ R + t``, angles ``θ = atan2(x, z − z_c)``
  in ``[θ0, θ1]`` from the crown, positive towards +x (``DEZoneShell``).

Graded zones: each radius class (sub-zone) gets its own sample and its own tiling. The
tiling of a class is aligned so that a block face (a mirror plane) lies on every internal
boundary ``z = z_k`` between classes, and on the lower x, y faces of the zone. Spheres of
class k are kept only where they lie wholly between its bounds, so the transition is a
plane that both classes touch from either side, as they touched the sample walls: no
overlaps across it and no sphere straddling it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geosim.errors import ConfigError
from geosim.packing.flip import OVERLAP_TOL, Packing, block_box, tile, trim_box


@dataclass(frozen=True)
class BoxRegion:
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]

    def bounds(self):
        return np.asarray(self.lo, float), np.asarray(self.hi, float)

    def contains(self, position: np.ndarray, radius: np.ndarray) -> np.ndarray:
        """bool (n,): the sphere lies wholly inside the box."""
        lo, hi = self.bounds()
        r = (1.0 - OVERLAP_TOL) * radius[:, None]
        return np.all((position - r >= lo) & (position + r <= hi), axis=1)

    def volume(self) -> float:
        lo, hi = self.bounds()
        return float(np.prod(hi - lo))


@dataclass(frozen=True)
class TunnelBoxRegion(BoxRegion):
    """Box minus the tunnel core of radius ``tunnel_radius`` on the axis ``(x=0, z=z_c)``."""

    tunnel_radius: float = 0.0
    axis_z: float = 0.0

    def contains(self, position, radius):
        inside = super().contains(position, radius)
        rho = np.hypot(position[:, 0], position[:, 2] - self.axis_z)
        return inside & (rho - (1.0 - OVERLAP_TOL) * radius >= self.tunnel_radius)


@dataclass(frozen=True)
class ShellRegion:
    """Annular sector of the tunnel, ``y`` in ``[y0, y1]``."""

    tunnel_radius: float
    thickness: float
    angles_deg: tuple[float, float]
    y: tuple[float, float]
    axis_z: float

    def bounds(self):
        ro = self.tunnel_radius + self.thickness
        return (np.array([-ro, self.y[0], self.axis_z - ro]),
                np.array([ro, self.y[1], self.axis_z + ro]))

    def contains(self, position, radius):
        rr = (1.0 - OVERLAP_TOL) * radius
        x, y, z = position[:, 0], position[:, 1], position[:, 2] - self.axis_z
        rho = np.hypot(x, z)
        ok = (y - rr >= self.y[0]) & (y + rr <= self.y[1])
        ok &= (rho - rr >= self.tunnel_radius) & (rho + rr <= self.tunnel_radius
                                                  + self.thickness)
        a0, a1 = (math.radians(a) for a in self.angles_deg)
        if a1 - a0 < 2 * math.pi - 1e-12:
            # distance to the two bounding half-planes through the axis (in the x-z plane)
            th = np.arctan2(x, z)
            d0 = x * math.cos(a0) - z * math.sin(a0)       # > 0 on the +θ side of a0
            d1 = -(x * math.cos(a1) - z * math.sin(a1))    # > 0 on the −θ side of a1
            ok &= (th >= a0) & (th <= a1) & (d0 >= rr) & (d1 >= rr)
        return ok


@dataclass(frozen=True)
class ZoneClass:
    """One radius class of a zone: ``z`` band it fills and where its block faces align."""

    name: str
    radius_mean: float
    radius_spread: float
    z: tuple[float, float]
    align_z: float


def region_of(scene) -> BoxRegion | ShellRegion:
    """The region of a :class:`~geosim.scene.model.TunnelScene`'s DE zone."""
    zone, t = scene.de_zone, scene.tunnel
    if zone is None:
        raise ConfigError("the scene has no DE zone to pack", "de_zone", None)
    r, zc = t.diameter / 2, -t.axis_depth
    if zone.shape == "box":
        return TunnelBoxRegion((zone.x[0], zone.y[0], zone.z[0]),
                               (zone.x[1], zone.y[1], zone.z[1]), r, zc)
    return ShellRegion(r, zone.thickness, tuple(zone.angles), tuple(zone.y), zc)


def zone_classes(scene) -> list[ZoneClass]:
    """Radius classes of the scene's DE zone, with their z bands and alignment planes.

    A class with a neighbour above aligns its blocks on its top plane; otherwise on its
    bottom plane.

    Raises
    ------
    ConfigError
        A band thinner than the class's largest sphere (naming the sub-zone).
    """
    zone = scene.de_zone
    lo, hi = region_of(scene).bounds()
    subs = []
    for i, sub in enumerate(zone.subzones):
        z = tuple(sub.z) if sub.z is not None else (float(lo[2]), float(hi[2]))
        dmax = 2 * sub.radius_mean * (1 + sub.radius_spread)
        if z[1] - z[0] < dmax:
            raise ConfigError(f"is thinner than its largest sphere (diameter {dmax:g} m)",
                              f"de_zone.subzones[{i}].z", list(z))
        subs.append((z, sub))
    out = []
    for z, sub in subs:
        has_above = any(abs(z[1] - other[0]) < 1e-9 for other, _ in subs)
        out.append(ZoneClass(sub.name, sub.radius_mean, sub.radius_spread, z,
                             z[1] if has_above else z[0]))
    return out


def check_thickness(region, rmax: float, path: str = "de_zone") -> None:
    """Refuse a region thinner than the largest sphere's diameter in some direction."""
    lo, hi = region.bounds()
    ext = hi - lo
    if isinstance(region, ShellRegion):
        ext = np.array([region.thickness, ext[1], region.thickness])
    k = int(np.argmin(ext))
    if ext[k] < 2 * rmax:
        name = "thickness" if isinstance(region, ShellRegion) and k != 1 else "xyz"[k]
        raise ConfigError(f"makes the zone thinner ({ext[k]:g} m) than its largest sphere "
                          f"(diameter {2 * rmax:g} m)", f"{path}.{name}", float(ext[k]))


def fill_region(region, classes: list[ZoneClass], samples: list,
                relax_with: dict | None = None, seams: bool = True) -> Packing:
    """Tile each class's sample over its band of ``region``, relax, keep whole spheres.

    Parameters
    ----------
    region : BoxRegion or ShellRegion
    classes : list of ZoneClass
    samples : list of :class:`~geosim.packing.sample.Sample`, one per class
    relax_with : dict, optional
        Keyword arguments of :func:`~geosim.packing.relax.relax` (``kn``, ``ks_kn``,
        ``friction``, ``density``, ``max_steps``); each class's tiling of whole blocks is
        relaxed inside walls on the block faces before it is trimmed. None: no relaxation.
    seams : bool
        Flip each sample with its seam spheres (:mod:`geosim.packing.seams`); those on
        the faces of the box of whole blocks straddle it and are left out before the
        relaxation (they would cross its walls), as trimming would drop them anyway.

    Returns
    -------
    Packing
        ``subzone`` is the class index; ``attrs`` carry the relaxation figures.
    """
    from geosim.packing.relax import relax

    lo, hi = region.bounds()
    pos, rad, sub = [], [], []
    attrs: dict = {"subzone_names": ",".join(c.name for c in classes)}
    for k, (cl, s) in enumerate(zip(classes, samples, strict=True)):
        check_thickness(region, float(s.radius.max()))
        blo = np.array([lo[0], lo[1], max(lo[2], cl.z[0])])
        bhi = np.array([hi[0], hi[1], min(hi[2], cl.z[1])])
        origin = np.array([lo[0], lo[1], cl.align_z])
        tlo, thi = block_box(s.edge, blo, bhi, origin)
        p, r = tile(*s.flip_set(seams), s.edge, tlo, thi, origin)
        inside = trim_box(p, r, tlo, thi)
        p, r = p[inside], r[inside]
        if relax_with is not None:
            whole = Packing(p, r, k)
            whole, rep = relax(whole, box=(tlo, thi), **relax_with)
            p, r = whole.position, whole.radius
            attrs[f"relax_{cl.name}_spheres"] = whole.n
            attrs[f"relax_{cl.name}_steps"] = rep.steps
            attrs[f"relax_{cl.name}_time_s"] = rep.wall_time
            attrs[f"relax_{cl.name}_unbalanced"] = rep.unbalanced
            attrs[f"relax_{cl.name}_max_overlap"] = rep.max_overlap_after
        keep = region.contains(p, r)
        band = (1.0 - OVERLAP_TOL) * r
        keep &= (p[:, 2] - band >= cl.z[0]) & (p[:, 2] + band <= cl.z[1])
        pos.append(p[keep])
        rad.append(r[keep])
        sub.append(np.full(int(keep.sum()), k, np.int32))
    return Packing(np.concatenate(pos), np.concatenate(rad), np.concatenate(sub), attrs)
