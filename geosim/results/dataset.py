"""The results file: one netCDF dataset per run (xarray), its layout fixed here.

Dimensions: ``stage``, ``section``, ``angle``, ``probe``, ``component`` (x, y, z),
``node``, ``element``, ``tensor`` (xx, yy, zz, xy, yz, zx), ``surface_x``, ``check``.
Every variable carries ``units`` and ``long_name``; the file carries the resolved scene as
TOML text (attribute ``scene``), the geosim version and the conventions. The layout is
specified in docs/results.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from geosim import __version__

COMPONENTS = ["x", "y", "z"]
TENSOR = ["xx", "yy", "zz", "xy", "yz", "zx"]
CONVENTIONS = (
    "z up, ground surface at z = 0, tunnel axis along y at x = 0; SI units. Angle round the "
    "lining in degrees from the crown (0) through the spring line at +x (90) to the invert "
    "(180). Thrust positive in compression; bending moment positive when the inner face of "
    "the lining is in tension; shear V = (1/R) dM/d(angle). Stresses tension positive."
)


@dataclass
class StageSnapshot:
    """What the results keep of the state at the end of one stage."""

    name: str
    kind: str
    converged: bool
    steps: int
    wall_time: float
    unbalanced_force: float
    displacement: np.ndarray  # (n_node, 3) m
    stress: np.ndarray  # (n_element, 6) Pa
    thrust: np.ndarray  # (n_section, n_angle) N/m, NaN where the lining is off
    shear: np.ndarray
    moment: np.ndarray
    probes: np.ndarray  # (n_probe, 3) m
    settlement: np.ndarray  # (n_surface_x,) m, positive downwards
    history_step: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    history_force: np.ndarray = field(default_factory=lambda: np.zeros(0))
    volume_loss: float = float("nan")
    message: str = ""
    particle_position: np.ndarray | None = None  # (n_particle, 3) m, in packing order
    particle_active: np.ndarray | None = None  # (n_particle,) bool
    particle_contact_force: np.ndarray | None = None  # (n_particle,) N, sum of |f_c|


@dataclass
class ResultsLayout:
    """The coordinates fixed by the scene and the mesh."""

    sections: np.ndarray  # (n_section,) m
    angles: np.ndarray  # (n_angle,) degrees
    probe_names: list[str]
    node_position: np.ndarray  # (n_node, 3) m
    surface_x: np.ndarray  # (n_surface_x,) m
    element_nodes: np.ndarray | None = None  # (n_element, 8) hex8 connectivity (VTK order)
    particle_radius: np.ndarray | None = None  # (n_particle,) m
    shell_nodes: np.ndarray | None = None  # (n_shell, 4) lining quad4 connectivity


def _var(dims, data, units: str, long_name: str, **attrs):
    return (dims, data, {"units": units, "long_name": long_name, **attrs})


def build_dataset(layout: ResultsLayout, snaps: list[StageSnapshot], scene_toml: str,
                  extra_attrs: dict | None = None):
    """Assemble the xarray Dataset of a run from its stage snapshots."""
    import xarray as xr

    n_check = max([len(s.history_step) for s in snaps] + [1])

    def padded(attr, fill):
        out = np.full((len(snaps), n_check), fill, dtype=float)
        for i, s in enumerate(snaps):
            h = getattr(s, attr)
            out[i, : len(h)] = h
        return out

    data_vars = {
        "lining_thrust": _var(("stage", "section", "angle"),
                              np.stack([s.thrust for s in snaps]), "N/m",
                              "lining thrust per metre of tunnel (compression positive)"),
        "lining_shear": _var(("stage", "section", "angle"), np.stack([s.shear for s in snaps]),
                             "N/m", "lining shear force per metre of tunnel"),
        "lining_moment": _var(("stage", "section", "angle"),
                              np.stack([s.moment for s in snaps]), "N m/m",
                              "lining bending moment per metre (inner face in tension positive)"),
        "probe_displacement": _var(("stage", "probe", "component"),
                                   np.stack([s.probes for s in snaps]), "m",
                                   "displacement at the named probes (nearest node)"),
        "surface_settlement": _var(("stage", "surface_x"),
                                   np.stack([s.settlement for s in snaps]), "m",
                                   "settlement of the ground surface (downwards positive) "
                                   "across the tunnel at the middle section"),
        "node_displacement": _var(("stage", "node", "component"),
                                  np.stack([s.displacement for s in snaps]), "m",
                                  "nodal displacement at the end of each stage"),
        "element_stress": _var(("stage", "element", "tensor"),
                               np.stack([s.stress for s in snaps]), "Pa",
                               "mean element stress (tension positive)"),
        "node_position": _var(("node", "component"), layout.node_position, "m",
                              "reference node coordinates"),
        **({"element_nodes": _var(("element", "corner"), layout.element_nodes.astype(np.int64),
                                  "1", "hex8 node indices (VTK order)")}
           if layout.element_nodes is not None else {}),
        **({"shell_nodes": _var(("shell", "shell_corner"), layout.shell_nodes.astype(np.int64),
                                "1", "lining quad4 node indices")}
           if layout.shell_nodes is not None else {}),
        "stage_converged": _var(("stage",), np.array([s.converged for s in snaps]), "1",
                                "stage reached equilibrium within its step limit"),
        "stage_steps": _var(("stage",), np.array([s.steps for s in snaps], np.int64), "1",
                            "time steps taken by the stage"),
        "stage_wall_time": _var(("stage",), np.array([s.wall_time for s in snaps]), "s",
                                "wall-clock time of the stage"),
        "stage_unbalanced_force": _var(("stage",),
                                       np.array([s.unbalanced_force for s in snaps]), "1",
                                       "final unbalanced-force ratio of the stage"),
        "stage_volume_loss": _var(("stage",), np.array([s.volume_loss for s in snaps]), "1",
                                  "tunnel volume loss reached (fraction of the tunnel area), mean "
                                  "over the wall rings; with a DE zone over those a diameter or "
                                  "more from it"),
        "stage_kind": _var(("stage",), np.array([s.kind for s in snaps], dtype=object), "",
                           "kind of stage"),
        # NUL cannot be stored in a netCDF character array (it is the padding): dropped
        "stage_message": _var(("stage",), np.array([s.message.replace("\x00", "")
                                                    for s in snaps], dtype=object),
                              "", "note on how the stage ended"),
        "history_step": _var(("stage", "check"), padded("history_step", np.nan), "1",
                             "step of each convergence check (NaN: none)"),
        "history_unbalanced_force": _var(("stage", "check"), padded("history_force", np.nan),
                                         "1", "unbalanced-force ratio at each check"),
    }
    if layout.particle_radius is not None:
        data_vars.update({
            "particle_radius": _var(("particle",), layout.particle_radius, "m",
                                    "sphere radius"),
            "particle_position": _var(("stage", "particle", "component"),
                                      np.stack([s.particle_position for s in snaps]), "m",
                                      "sphere centre at the end of each stage"),
            "particle_active": _var(("stage", "particle"),
                                    np.stack([s.particle_active for s in snaps]), "1",
                                    "sphere present in the stage (removed by a void: 0)"),
        })
        if all(s.particle_contact_force is not None for s in snaps):
            data_vars["particle_contact_force"] = _var(
                ("stage", "particle"), np.stack([s.particle_contact_force for s in snaps]), "N",
                "sum of the magnitudes of the sphere-sphere contact forces on the sphere "
                "at the end of each stage")
    coords = {
        "stage": ("stage", np.array([s.name for s in snaps], dtype=object)),
        "section": ("section", layout.sections, {"units": "m", "long_name": "axial position y"}),
        "angle": ("angle", layout.angles,
                  {"units": "degree", "long_name": "angle from the crown towards +x"}),
        "probe": ("probe", np.array(layout.probe_names, dtype=object)),
        "component": ("component", np.array(COMPONENTS, dtype=object)),
        "tensor": ("tensor", np.array(TENSOR, dtype=object)),
        "surface_x": ("surface_x", layout.surface_x, {"units": "m", "long_name": "x"}),
    }
    attrs = {"geosim_version": __version__, "scene": scene_toml, "conventions": CONVENTIONS,
             "title": "geosim results"}
    attrs.update(extra_attrs or {})
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def write_dataset(ds, path) -> None:
    """Write to a temporary name beside ``path`` and rename: never a half-written file."""
    from geosim.mesh.io import atomic_path

    enc = {name: {"zlib": True, "complevel": 4} for name, v in ds.data_vars.items()
           if v.dtype.kind == "f" and v.size > 1000}
    # Strings as fixed-length character arrays: HDF5's variable-length string conversion
    # was seen to crash (SIGSEGV in H5T__conv_vlen) when a file was reopened in a process
    # that had also loaded VTK; char arrays avoid that code path.
    for name, v in {**ds.data_vars, **ds.coords}.items():
        if v.dtype.kind in ("O", "U"):
            enc[name] = {"dtype": "S1"}
    with atomic_path(path, suffix=".nc") as tmp:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=enc)
        _flush_to_disk(tmp)


def _flush_to_disk(path) -> None:
    """fsync a written file, so that the rename that follows never exposes an empty one
    after a power cut (a killed process needs no more than the rename)."""
    import os

    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
