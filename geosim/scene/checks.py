"""Consistency checks across fields, each naming the exact field that is wrong.

pydantic checks each value on its own; here live the rules that tie values together: a DE
zone inside the domain, a tunnel that fits, stages in a possible order, a void centre inside
the DE zone, dilatancy not above friction.
"""

from __future__ import annotations

import math

from geosim.errors import ConfigError
from geosim.scene.model import (
    AnyScene,
    BeamScene,
    DEZoneBox,
    DEZoneShell,
    MohrCoulombMaterial,
    PlateScene,
    TriaxialScene,
    TunnelScene,
)

_ALLOWED_STAGES = {
    "tunnel": {"initial", "excavate", "line", "void"},
    "beam": {"load"},
    "plate": {"load"},
    "triaxial": {"triaxial"},
}


def _fail(message: str, path: str, value: object = ConfigError._NO_VALUE) -> None:
    raise ConfigError(message, path, value)


def _check_range(r: tuple[float, float], path: str) -> None:
    if not r[0] < r[1]:
        _fail("must be increasing [low, high]", path, list(r))


def _check_within(r: tuple[float, float], lo: float, hi: float, path: str, what: str) -> None:
    if r[0] < lo - 1e-12 or r[1] > hi + 1e-12:
        _fail(f"lies outside the {what} [{lo:g}, {hi:g}]", path, list(r))


def check_scene(scene: AnyScene, source: str | None = None) -> None:
    """Raise :class:`ConfigError` (naming ``source``) on the first inconsistency."""
    try:
        _check_materials(scene)
        _check_stage_kinds(scene)
        if isinstance(scene, TunnelScene):
            _check_tunnel(scene)
        elif isinstance(scene, (BeamScene, PlateScene)):
            _check_structure(scene)
        elif isinstance(scene, TriaxialScene):
            _check_triaxial(scene)
    except ConfigError as exc:
        if source:
            raise exc.with_source(source) from None
        raise


def _material(scene: AnyScene, name: str, path: str):
    if name not in scene.materials:
        have = ", ".join(sorted(scene.materials)) or "none"
        _fail(f"names no material in [materials] (defined: {have})", path, name)
    return scene.materials[name]


def _check_materials(scene: AnyScene) -> None:
    for name, mat in scene.materials.items():
        if isinstance(mat, MohrCoulombMaterial) and mat.dilatancy > mat.friction:
            _fail(
                f"must not exceed the friction angle ({mat.friction:g} degrees)",
                f"materials.{name}.dilatancy",
                mat.dilatancy,
            )
        if isinstance(mat, MohrCoulombMaterial) and mat.friction == 0 and mat.cohesion == 0:
            _fail("a soil with no friction needs cohesion > 0", f"materials.{name}.cohesion", 0.0)


def _check_stage_kinds(scene: AnyScene) -> None:
    allowed = _ALLOWED_STAGES[scene.kind]
    for i, st in enumerate(scene.stages):
        if st.kind not in allowed:
            _fail(
                f"is not a stage of a {scene.kind} scene (allowed: {', '.join(sorted(allowed))})",
                f"stages[{i}].kind",
                st.kind,
            )


def _check_tunnel(scene: TunnelScene) -> None:
    d, t = scene.domain, scene.tunnel
    _material(scene, d.material, "domain.material")
    _material(scene, t.lining.material, "tunnel.lining.material")
    r = t.diameter / 2
    if t.axis_depth - r <= 0:
        _fail(f"puts the crown above the ground surface (radius {r:g} m)", "tunnel.axis_depth",
              t.axis_depth)
    if t.axis_depth + r >= d.depth:
        _fail(f"puts the invert below the bottom of the domain (depth {d.depth:g} m)",
              "tunnel.axis_depth", t.axis_depth)
    if r >= d.width / 2:
        _fail(f"does not fit in the domain width {d.width:g} m", "tunnel.diameter", t.diameter)
    if t.length is not None and t.length > d.length:
        _fail(f"exceeds the domain length {d.length:g} m", "tunnel.length", t.length)
    if t.lining.thickness >= r:
        _fail(f"must be smaller than the tunnel radius {r:g} m", "tunnel.lining.thickness",
              t.lining.thickness)
    m = scene.mesh
    if m.near > m.far:
        _fail(f"must not exceed mesh.far ({m.far:g} m)", "mesh.near", m.near)
    if math.pi * t.diameter / m.near < 8:
        _fail("gives fewer than 8 elements round the tunnel wall", "mesh.near", m.near)
    if m.axial > m.axial_far:
        _fail(f"must not exceed mesh.axial_far ({m.axial_far:g} m)", "mesh.axial", m.axial)
    for name, p in scene.probes.items():
        _check_point_in_domain(scene, p, f"probes.{name}")
    if scene.de_zone is not None:
        _check_de_zone(scene)
    _check_tunnel_stages(scene)


def _check_point_in_domain(scene: TunnelScene, p, path: str) -> None:
    d = scene.domain
    x, y, z = p
    if not (-d.width / 2 <= x <= d.width / 2 and 0 <= y <= d.length and -d.depth <= z <= 0):
        _fail(
            f"lies outside the domain x in [{-d.width / 2:g}, {d.width / 2:g}], "
            f"y in [0, {d.length:g}], z in [{-d.depth:g}, 0]",
            path,
            list(p),
        )


def de_zone_z_extent(scene: TunnelScene) -> tuple[float, float]:
    """Vertical extent of the DE zone, m."""
    z = scene.de_zone
    if isinstance(z, DEZoneBox):
        return z.z
    zc, r = -scene.tunnel.axis_depth, scene.tunnel.diameter / 2
    a0, a1 = (math.radians(a) for a in z.angles)
    outer = r + z.thickness
    # Height of the shell sector: extremes of cos over [a0, a1] times the radii.
    cands = [math.cos(a0), math.cos(a1)] + ([1.0] if a0 <= 0 <= a1 else [])
    cands += [-1.0] if a0 <= -math.pi or a1 >= math.pi else []
    top = max(c * (outer if c > 0 else r) for c in cands)
    bottom = min(c * (r if c > 0 else outer) for c in cands)
    return zc + bottom, zc + top


def _check_de_zone(scene: TunnelScene) -> None:
    z, d, t = scene.de_zone, scene.domain, scene.tunnel
    r = t.diameter / 2
    zc = -t.axis_depth
    _check_range(z.y, "de_zone.y")
    _check_within(z.y, 0.0, d.length, "de_zone.y", "domain length y")
    if isinstance(z, DEZoneBox):
        for ax, lo, hi in (("x", -d.width / 2, d.width / 2), ("z", -d.depth, 0.0)):
            _check_range(getattr(z, ax), f"de_zone.{ax}")
            _check_within(getattr(z, ax), lo, hi, f"de_zone.{ax}", f"domain {ax}-range")
        # A box wholly inside the tunnel core holds no soil.
        corners = [(x, zz) for x in z.x for zz in z.z]
        if all(math.hypot(x, zz - zc) < r for x, zz in corners):
            _fail("lies entirely inside the tunnel core", "de_zone.x", list(z.x))
    elif isinstance(z, DEZoneShell):
        a0, a1 = z.angles
        if not -180 <= a0 < a1 <= 180:
            _fail("must be increasing within [-180, 180] degrees", "de_zone.angles", [a0, a1])
        outer = r + z.thickness
        if outer >= d.width / 2 or t.axis_depth - outer <= 0 or t.axis_depth + outer >= d.depth:
            _fail(f"makes the shell (outer radius {outer:g} m) leave the domain",
                  "de_zone.thickness", z.thickness)
    zlo, zhi = de_zone_z_extent(scene)
    _check_subzones(z, zlo, zhi, "de_zone")


def _check_subzones(zone, zlo: float, zhi: float, prefix: str) -> None:
    names = set()
    spans = []
    for i, sub in enumerate(zone.subzones):
        path = f"{prefix}.subzones[{i}]"
        if sub.name in names:
            _fail("repeats a sub-zone name", f"{path}.name", sub.name)
        names.add(sub.name)
        span = sub.z if sub.z is not None else (zlo, zhi)
        if sub.z is not None:
            _check_range(sub.z, f"{path}.z")
            _check_within(sub.z, zlo, zhi, f"{path}.z", "DE zone's vertical extent")
        rmax = sub.radius_mean * (1 + sub.radius_spread)
        if span[1] - span[0] < 2 * rmax:
            _fail(f"is thinner than its largest sphere (diameter {2 * rmax:g} m)", f"{path}.z",
                  list(span))
        spans.append((span[0], span[1], i))
    spans.sort()
    for (a0, a1, i), (b0, b1, j) in zip(spans, spans[1:], strict=False):
        if b0 < a1 - 1e-12:
            _fail(f"overlaps sub-zone {prefix}.subzones[{i}] (z in [{a0:g}, {a1:g}])",
                  f"{prefix}.subzones[{j}].z", [b0, b1])
        if b0 > a1 + 1e-12:
            _fail(f"leaves z in [{a1:g}, {b0:g}] of the DE zone without spheres",
                  f"{prefix}.subzones[{j}].z", [b0, b1])
    if spans[0][0] > zlo + 1e-12 or spans[-1][1] < zhi - 1e-12:
        _fail(f"must cover the DE zone's vertical extent [{zlo:g}, {zhi:g}]",
              f"{prefix}.subzones", [list(s[:2]) for s in spans])


def point_in_de_zone(scene: TunnelScene, p, tol: float = 1e-9) -> bool:
    """True if ``p`` lies in the DE zone (its boundary included)."""
    z, t = scene.de_zone, scene.tunnel
    x, y, zz = p
    r, zc = t.diameter / 2, -t.axis_depth
    if not z.y[0] - tol <= y <= z.y[1] + tol:
        return False
    dist = math.hypot(x, zz - zc)
    if dist < r - tol:
        return False
    if isinstance(z, DEZoneBox):
        return z.x[0] - tol <= x <= z.x[1] + tol and z.z[0] - tol <= zz <= z.z[1] + tol
    angle = math.degrees(math.atan2(x, zz - zc))
    return dist <= r + z.thickness + tol and z.angles[0] - 1e-9 <= angle <= z.angles[1] + 1e-9


def _check_tunnel_stages(scene: TunnelScene) -> None:
    seen: dict[str, int] = {}
    for i, st in enumerate(scene.stages):
        path = f"stages[{i}]"
        if i == 0 and st.kind != "initial":
            _fail("the first stage must be 'initial' (the geostatic state)", f"{path}.kind", st.kind)
        if i > 0 and st.kind == "initial":
            _fail("'initial' can only be the first stage", f"{path}.kind", st.kind)
        if st.kind in ("excavate", "line") and st.kind in seen:
            what = "removes the tunnel core again" if st.kind == "excavate" else "lines the tunnel again"
            _fail(f"{what} (already done in stages[{seen[st.kind]}])", f"{path}.kind", st.kind)
        if st.kind == "line" and "excavate" not in seen:
            _fail("cannot line the tunnel before the core is excavated", f"{path}.kind", st.kind)
        if st.kind == "line":
            exc = scene.stages[seen["excavate"]]
            if exc.method in ("wished_in_place", "lining_contraction"):
                _fail(f"lines the tunnel again (stages[{seen['excavate']}], method = "
                      f"'{exc.method}', installed the lining)", f"{path}.kind", st.kind)
        if st.kind == "void":
            if scene.de_zone is None or not scene.de_zone.enabled:
                _fail("needs a DE zone (de_zone is missing or disabled)", f"{path}.kind", st.kind)
            if "excavate" not in seen:
                _fail("cannot grow a void before the tunnel is excavated", f"{path}.kind", st.kind)
            if not point_in_de_zone(scene, st.centre):
                _fail("lies outside the DE zone", f"{path}.centre", list(st.centre))
            radii = st.radii
            for k in range(1, len(radii)):
                if radii[k] <= radii[k - 1]:
                    _fail("must grow from stage to stage (strictly increasing)",
                          f"{path}.radii[{k}]", radii[k])
        if st.kind == "excavate" and st.method == "wished_in_place":
            first = scene.stages[0]
            if first.kind == "initial" and first.uniform_stress is None:
                _fail("wished-in-place needs stages[0].uniform_stress", f"{path}.method", st.method)
        seen.setdefault(st.kind, i)


def _check_structure(scene: BeamScene | PlateScene) -> None:
    geom = scene.beam if isinstance(scene, BeamScene) else scene.plate
    section = "beam" if isinstance(scene, BeamScene) else "plate"
    mat = _material(scene, geom.material, f"{section}.material")
    if mat.model != "elastic":
        _fail("must name an elastic material", f"{section}.material", geom.material)
    if isinstance(scene, PlateScene) and scene.plate.thickness >= min(scene.plate.size) / 2:
        _fail("is too thick for a plate (at least half its span)", "plate.thickness",
              scene.plate.thickness)
    if scene.sphere is not None:
        x, y, _ = scene.sphere.position
        if isinstance(scene, BeamScene):
            b = scene.beam
            inside = 0 <= x <= b.length and -b.width / 2 <= y <= b.width / 2
        else:
            a, bb = scene.plate.size
            inside = 0 <= x <= a and 0 <= y <= bb
        if not inside:
            _fail(f"is not above the {section}", "sphere.position", list(scene.sphere.position))


def _check_triaxial(scene: TriaxialScene) -> None:
    mat = _material(scene, scene.target, "target")
    if not isinstance(mat, MohrCoulombMaterial):
        _fail("must name a Mohr–Coulomb material", "target", scene.target)
