"""A short, cheap description of a scene: what `geosim check` prints."""

from __future__ import annotations

import math

from geosim.geometry.layout import axial_segments, de_zone_volume, estimate_spheres, fe_volume
from geosim.scene.model import AnyScene, BeamScene, PlateScene, TriaxialScene, TunnelScene


def describe(scene: AnyScene, count_elements: bool = True) -> dict:
    """Key figures of a scene as a plain dict (SI units).

    For a tunnel, the element and node counts come from meshing the cross-section only
    (a fraction of a second) times the number of axial layers; the sphere count is an
    estimate from the DE zone's volume, porosity and radii.
    """
    out: dict = {"name": scene.name, "kind": scene.kind,
                 "stages": [_stage_text(s) for s in scene.stages]}
    if isinstance(scene, TunnelScene):
        d, t = scene.domain, scene.tunnel
        out["domain"] = f"x in [{-d.width / 2:g}, {d.width / 2:g}], y in [0, {d.length:g}], " \
                        f"z in [{-d.depth:g}, 0] m"
        out["tunnel"] = f"D = {t.diameter:g} m, axis at z = {-t.axis_depth:g} m, " \
                        f"lining t = {t.lining.thickness:g} m"
        out["fe_volume_m3"] = fe_volume(scene)
        out["de_zone_volume_m3"] = de_zone_volume(scene)
        out["spheres_estimate"] = estimate_spheres(scene)
        layers = sum(len(s.layers) for s in axial_segments(scene))
        out["axial_layers"] = layers
        if count_elements:
            from geosim.geometry.gmsh_model import mesh_section

            sec = mesh_section(scene)
            per_layer_de = int((sec.region == 2).sum())
            de_layers = sum(len(s.layers) for s in axial_segments(scene) if s.zone_is_de)
            out["hex8"] = len(sec.quads) * layers - per_layer_de * de_layers
            out["nodes_estimate"] = len(sec.nodes) * (layers + 1)
    elif isinstance(scene, BeamScene):
        b = scene.beam
        out["beam"] = f"{b.length:g} x {b.width:g} x {b.height:g} m"
        out["hex8"] = math.prod(b.elements)
        out["nodes_estimate"] = math.prod(n + 1 for n in b.elements)
        out["spheres_estimate"] = 1 if scene.sphere else 0
    elif isinstance(scene, PlateScene):
        p = scene.plate
        out["plate"] = f"{p.size[0]:g} x {p.size[1]:g} m, t = {p.thickness:g} m"
        out["quad4"] = math.prod(p.elements)
        out["nodes_estimate"] = math.prod(n + 1 for n in p.elements)
        out["spheres_estimate"] = 1 if scene.sphere else 0
    elif isinstance(scene, TriaxialScene):
        out["sample"] = f"cube of {scene.sample.size:g} m"
        out["spheres_estimate"] = scene.sample.n_spheres
    return out


def _stage_text(stage) -> str:
    kind = stage.kind
    if kind == "initial":
        return f"initial (K0 = {stage.k0:g})"
    if kind == "excavate":
        return f"excavate ({stage.method}, volume loss {100 * stage.volume_loss:g} %)"
    if kind == "void":
        radii = ", ".join(f"{r:g}" for r in stage.radii)
        return f"void at {tuple(stage.centre)} with R_v = {radii} m ({len(stage.radii)} stages)"
    if kind == "load":
        return f"load (pressure {stage.pressure:g} Pa)"
    if kind == "triaxial":
        return f"triaxial (sigma_3 = {stage.confinement:g} Pa, to {100 * stage.axial_strain:g} %)"
    return kind
