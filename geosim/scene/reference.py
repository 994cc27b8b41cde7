"""The scene-file reference, generated from the pydantic models (docs/scenes.md)."""

from __future__ import annotations

import typing

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from geosim.scene import model as m

_SECTIONS: list[tuple[str, type[BaseModel], str]] = [
    ("top level (every scene)", m._SceneBase, "name, materials, stages, solver, output, probes"),
    ("`kind = \"tunnel\"`", m.TunnelScene, "the tunnel scene"),
    ("`[domain]`", m.Domain, ""),
    ("`[tunnel]`", m.Tunnel, ""),
    ("`[tunnel.lining]`", m.Lining, ""),
    ("`[mesh]` (tunnel)", m.TunnelMesh, ""),
    ("`[de_zone]` with `shape = \"box\"`", m.DEZoneBox, ""),
    ("`[de_zone]` with `shape = \"shell\"`", m.DEZoneShell, ""),
    ("`[[de_zone.subzones]]`", m.RadiusClass, ""),
    ("`[de_zone.particles]`, `[sphere.particles]`, `[sample.particles]`", m.ParticleParameters, ""),
    ("`[de_zone.interface]`, `[sphere.interface]`", m.ContactParameters, ""),
    ("`[materials.NAME]` with `model = \"elastic\"`", m.ElasticMaterial, ""),
    ("`[materials.NAME]` with `model = \"mohr_coulomb\"`", m.MohrCoulombMaterial, ""),
    ("`[[stages]]` `kind = \"initial\"`", m.InitialStage, ""),
    ("`[[stages]]` `kind = \"excavate\"`", m.ExcavateStage, ""),
    ("`[[stages]]` `kind = \"line\"`", m.LineStage, ""),
    ("`[[stages]]` `kind = \"void\"`", m.VoidStage, ""),
    ("`[[stages]]` `kind = \"load\"`", m.LoadStage, ""),
    ("`[[stages]]` `kind = \"triaxial\"`", m.TriaxialStage, ""),
    ("`[solver]`", m.Solver, ""),
    ("`[output]`", m.Output, ""),
    ("`kind = \"beam\"`: `[beam]`", m.BeamGeometry, ""),
    ("`kind = \"plate\"`: `[plate]`", m.PlateGeometry, ""),
    ("`[sphere]` (beam, plate)", m.Sphere, ""),
    ("`kind = \"triaxial\"`: `[sample]`", m.TriaxialSample, ""),
]


def _constraints(field) -> str:
    parts = []
    for meta in field.metadata:
        for attr, op in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="),
                         ("min_length", "length >=")):
            v = getattr(meta, attr, None)
            if v is not None:
                parts.append(f"{op} {v}")
    return ", ".join(parts)


def markdown() -> str:
    """The reference page: one table per section, fields with type, default and meaning."""
    lines = [
        "# Scene files",
        "",
        "A scene is a TOML file. Unknown keys are errors (with a suggestion), every number",
        "must be finite, and every message names the field's full path and the bad value.",
        "Any value can be overridden on the command line: `--set tunnel.diameter=4.0`.",
        "SI units; angles in degrees. This page is generated from `geosim/scene/model.py`",
        "(`python -m geosim.scene.reference > docs/scenes.md`).",
        "",
    ]
    for title, model, note in _SECTIONS:
        lines += [f"## {title}", ""]
        doc = (model.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
        if doc and not doc.startswith("Base"):
            lines += [doc, ""]
        if note:
            lines += [f"Holds: {note}.", ""]
        lines += ["| key | constraint | default | meaning |", "| --- | --- | --- | --- |"]
        inherited = m._SceneBase.model_fields if model is not m._SceneBase and issubclass(
            model, m._SceneBase) else {}
        for name, field in model.model_fields.items():
            if name in inherited:
                continue
            if field.is_required():
                default = "**required**"
            elif field.default_factory is not None:
                default = "(empty)"
            elif field.default is PydanticUndefined:
                default = ""
            else:
                default = f"`{field.default!r}`" if not isinstance(field.default, BaseModel) else "(defaults)"
            desc = field.description or ""
            args = typing.get_args(field.annotation)
            if typing.get_origin(field.annotation) is typing.Literal:
                desc = (desc + " " if desc else "") + "one of " + ", ".join(repr(a) for a in args)
            lines.append(f"| `{name}` | {_constraints(field)} | {default} | {desc} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print(markdown(), end="")
