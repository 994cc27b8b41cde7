"""Running a scene: the main job of ``geosim run``.

Builds and checks the mesh, writes it with its picture, the resolved scene and a summary;
for a tunnel scene without a DE zone it runs the construction stages on the finite
elements and writes ``results.nc``. The coupled FE-DE stages (a DE zone and its void
stages) are not yet wired into ``geosim run``: such a scene is meshed and the summary says
which stages did not run.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

from geosim import __version__
from geosim.scene.model import AnyScene


def output_directory(scene: AnyScene, output: str | Path | None) -> Path:
    """The folder of a run: ``output`` if given, else ``output.directory/<scene name>``."""
    return Path(output) if output is not None else Path(scene.output.directory) / scene.name


def _run_tunnel(scene, mesh, out: Path, say, progress: bool) -> list[dict]:
    """Run the stages (FE, or FE-DE with a DE zone), write results.nc atomically, and
    return a line per stage."""
    from geosim.results.dataset import build_dataset, write_dataset
    from geosim.scene.load import scene_to_toml
    from geosim.solver.progress import StageProgress
    from geosim.stages.record import fe_snapshot, particle_radius, probe_nodes, tunnel_layout
    from geosim.stages.tunnel import build_tunnel, run_one, stage_steps

    tm = build_tunnel(scene, mesh)
    if scene.de_zone is not None and scene.de_zone.enabled:
        from geosim.stages.coupled import attach_de

        say("  packing the DE zone (cached by its parameters)")
        tm.de = attach_de(tm, out / ".packing-cache")
        say(f"  {tm.de.n_spheres:,} spheres"
            + (" (from the cache)" if tm.de.packing_hit else ""))
    layout, line = tunnel_layout(scene, mesh)
    layout.particle_radius = particle_radius(tm)
    probes = probe_nodes(scene, mesh)
    snaps, lines = [], []
    steps = stage_steps(scene)
    for i, (st, radius) in enumerate(steps):
        label = st.kind if radius is None else f"void R = {radius:g} m"
        bar = StageProgress(f"  stage {i + 1}/{len(steps)} {label}",
                            scene.solver.force_tolerance) if progress else None
        rec = run_one(tm, st, radius, bar)
        if bar is not None:
            bar.close()
        tm.records.append(rec)
        snaps.append(fe_snapshot(tm, rec, layout, line, probes))
        r = rec.result
        say(f"  {rec.name}: {r.message}")
        if "message" in rec.notes:
            say(f"    {rec.notes['message']}")
        lines.append({"name": rec.name, "kind": rec.kind, "converged": r.converged,
                      "steps": r.steps, "wall_time_s": r.wall_time,
                      "unbalanced_force": r.force_ratio, **{k: v for k, v in rec.notes.items()
                                                             if k != "message"}})
    ds = build_dataset(layout, snaps, scene_to_toml(scene))
    write_dataset(ds, out / "results.nc")
    return lines


def run_scene(scene: AnyScene, output: str | Path | None = None,
              say: Callable[[str], None] = print, progress: bool = False,
              coupled: bool = False) -> dict:
    """Mesh ``scene``, write mesh.vtu, mesh.png, scene.toml and summary.json; return the summary."""
    from geosim.geometry.summary import describe
    from geosim.mesh.build import build_mesh
    from geosim.mesh.io import atomic_path, write_vtu
    from geosim.mesh.quality import check_jacobians
    from geosim.scene.load import scene_to_toml

    out = output_directory(scene, output)
    t0 = time.perf_counter()
    say(f"{scene.name}: meshing")
    mesh = build_mesh(scene)
    jmin = check_jacobians(mesh.nodes, mesh.hex8)
    t_mesh = time.perf_counter() - t0
    say(f"  {mesh.n_nodes:,} nodes, {len(mesh.hex8):,} hex8, {len(mesh.quad4):,} shells, "
        f"min scaled Jacobian {jmin:.3f} ({t_mesh:.2f} s)")
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "scene.toml") as tmp:
        tmp.write_text(scene_to_toml(scene), encoding="utf-8")
    files = ["scene.toml"]
    if len(mesh.hex8) or len(mesh.quad4):
        write_vtu(mesh, out / "mesh.vtu")
        files.append("mesh.vtu")
        if scene.output.picture:
            from geosim.plot.mesh import plot_mesh

            plot_mesh(mesh, out / "mesh.png",
                      title=f"{scene.name}: {len(mesh.hex8):,} hex8, {len(mesh.quad4):,} shells")
            files.append("mesh.png")
    stages_run, not_run = [], []
    from geosim.scene.model import TunnelScene

    if isinstance(scene, TunnelScene):
        if scene.de_zone is None or not scene.de_zone.enabled or coupled:
            stages_run = _run_tunnel(scene, mesh, out, say, progress)
            files.append("results.nc")
        else:
            not_run = [st.kind for st in scene.stages]
            say("  this scene has a DE zone: its coupled FE-DE stages are slow (tunnel_quick: "
                "1 to 5 minutes per stage on 2 cores) and the lining and void stages do not "
                "yet reach equilibrium, so they run only with --coupled; stages not run: "
                + ", ".join(not_run))
    summary = {
        "geosim_version": __version__,
        "scene": describe(scene, count_elements=False),
        "mesh": {
            "nodes": mesh.n_nodes,
            "hex8": len(mesh.hex8),
            "quad4": len(mesh.quad4),
            "min_scaled_jacobian": jmin,
            "face_sets": {k: len(v) for k, v in mesh.face_sets.items()},
            "wall_time_s": t_mesh,
        },
        "stages_run": stages_run,
        "stages_not_run": not_run,
        "files": files + ["summary.json"],
    }
    with atomic_path(out / "summary.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    say(f"  wrote {', '.join(summary['files'])}")
    return {"directory": str(out), **summary}
