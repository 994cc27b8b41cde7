"""Tunnel verification cases: the wished-in-place lining against its closed form."""

from __future__ import annotations

import time

import numpy as np

from geosim.scene.load import load_scene
from geosim.verify.references import lined_tunnel


def wished_in_place(near: float = 0.4, thickness: float = 0.2, overrides=()) -> dict:
    """Run ``workflows/wished_in_place.toml`` and compare the lining forces.

    Returns the thrust and moment at the crown (0°) and spring line (90°) from the FE
    shells and from :func:`~geosim.verify.references.lined_tunnel` (no slip), each FE value
    taken from the shell whose centroid is nearest the angle and the reference evaluated
    at that same centroid angle; ``error`` is the largest relative error of the four.
    """
    from geosim.fem.model import shell_resultants
    from geosim.results.lining import element_forces, lining_geometry
    from geosim.stages.tunnel import run_fe_stages

    scene = load_scene("wished_in_place", [f"mesh.near={near}",
                                           f"tunnel.lining.thickness={thickness}", *overrides])
    t0 = time.perf_counter()
    tm = run_fe_stages(scene)
    wall = time.perf_counter() - t0
    res = shell_resultants(tm.fe.model, tm.fe.state)
    zc = -scene.tunnel.axis_depth
    g = lining_geometry(tm.mesh.nodes, tm.mesh.quad4, zc)
    f = element_forces(g, res["N"], res["M"], res["Q"], res["frame"])
    soil, lin = scene.materials["soil"], scene.materials["lining"]
    st0 = scene.stages[0]
    ref = lined_tunnel(st0.uniform_stress, st0.k0, scene.tunnel.diameter / 2, soil.young,
                       soil.poisson, lin.young, lin.poisson, thickness, g.angle_deg, "none")
    out = {"fe": {}, "reference": {}, "errors": {}, "angle_deg": {}}
    for name, angle in (("crown", 0.0), ("spring_line", 90.0)):
        k = int(np.argmin(np.abs((g.angle_deg - angle + 180.0) % 360.0 - 180.0)))
        for q in ("thrust", "moment"):
            key = f"{q}_{name}"
            fe_v, ref_v = float(f[q][k]), float(getattr(ref, q)[k])
            out["fe"][key], out["reference"][key] = fe_v, ref_v
            out["errors"][key] = fe_v / ref_v - 1.0
            out["angle_deg"][key] = float(g.angle_deg[k])
    worst = max(out["errors"], key=lambda k: abs(out["errors"][k]))
    steps = sum(r.result.steps for r in tm.records)
    return {
        "value": out["fe"][worst], "reference": out["reference"][worst],
        "error": out["errors"][worst], "worst": worst, "details": out,
        "elements": len(tm.mesh.hex8), "shells": len(tm.mesh.quad4), "steps": steps,
        "wall": wall, "converged": all(r.result.converged for r in tm.records),
        "quantity": "the worst of thrust (N/m) and moment (N m/m) at the crown and spring "
                    "line, named in the inputs",
        "inputs": {"p_v": st0.uniform_stress, "k0": st0.k0,
                   "radius": scene.tunnel.diameter / 2,
                   "quantity": worst.split("_", 1)[0], "angle_deg": out["angle_deg"][worst],
                   "soil": {"E": soil.young, "nu": soil.poisson},
                   "lining": {"E": lin.young, "nu": lin.poisson, "t": thickness},
                   "slip": "none", "mesh_near": near},
    }
