"""Running a scene: the main job of ``geosim run``.

This version builds and checks the mesh, writes it with its picture, the resolved scene and
a summary. The construction stages (initial stress, excavation, lining, void) run on the
finite-discrete element solver and are added here stage by stage as the solver lands.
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


def run_scene(scene: AnyScene, output: str | Path | None = None,
              say: Callable[[str], None] = print) -> dict:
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
        "stages_run": [],
        "files": files + ["summary.json"],
    }
    with atomic_path(out / "summary.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    say(f"  wrote {', '.join(summary['files'])}")
    return {"directory": str(out), **summary}
