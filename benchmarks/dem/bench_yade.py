"""geosim vs YADE on the same DE scenes: deposition physics, then dense-loop speed.

Usage (from the repository root)::

    python benchmarks/dem/bench_yade.py --n0 6250 --dep-steps 12000 --tiles 2 8 \
        --steps 1000 --threads 1 2 --json bench_dem.json

1. Deposition of ``n0`` spheres (scene.py) in both codes for the same number of steps;
   porosity of an interior box and mean coordination (geosim's measurement kernels
   applied to both end states).
2. The settled geosim packing is mirror-tiled to ``n0 × tile`` spheres; both codes
   load it, warm up, and the dense quasi-static loop is timed (particle-steps per second).
3. The same with rolling resistance (YADE CohFrictMat moment law) when ``--rolling``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from scene import deposition_scene, mirror_tile, save  # noqa: E402

import geosim.dem as dem  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


def geosim_setup(scene, pos=None):
    mats = dem.make_materials(scene["young"], scene["stiffness_ratio"], scene["friction_deg"],
                              scene["density"], damping=scene["damping"],
                              rolling_stiffness=scene["rolling_stiffness"],
                              rolling_plastic=scene["rolling_plastic"])
    p = np.asarray(scene["pos"] if pos is None else pos)
    st = dem.make_state(p, np.asarray(scene["radius"]), mats)
    sx, sy = scene.get("side_x", scene["side"]), scene.get("side_y", scene["side"])
    walls = dem.box_walls([0, 0, 0], [sx, sy, scene["height"]], top=False)
    return st, mats, walls


def run_yade(scene, mode, steps, warm, threads):
    with tempfile.TemporaryDirectory() as tmp:
        sp = os.path.join(tmp, "scene.json")
        out = os.path.join(tmp, "out.npz")
        save(scene, sp)
        cmd = ["yade", "-n", "-x", f"-j{threads}", os.path.join(HERE, "yade_side.py"), sp, out,
               mode, str(steps), str(warm)]
        t0 = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=7200)
        if res.returncode != 0 or not os.path.exists(out):
            raise RuntimeError(f"yade failed: {res.stdout[-2000:]}\n{res.stderr[-2000:]}")
        d = dict(np.load(out))
        d["total"] = time.perf_counter() - t0
        return d


def physics(pos, radius, side_x, side_y, r_mean):
    """Porosity of an interior box and mean coordination of the spheres inside it."""
    mats = dem.make_materials(1.0, 1.0, 30.0, 1.0)
    st = dem.make_state(pos, radius, mats)
    nl = dem.NeighbourList(1e-9 * r_mean, sort_every=0)
    nl.build(st)
    top = np.percentile(pos[:, 2] + radius, 99)
    lo = np.array([3 * r_mean, 3 * r_mean, 3 * r_mean])
    hi = np.array([side_x - 3 * r_mean, side_y - 3 * r_mean, top - 4 * r_mean])
    por = dem.porosity(st, lo, hi)
    z = dem.coordination_number(st, nl, region=(lo, hi))
    return dict(porosity=por, coordination=z, top=float(top))


def geosim_time(scene, steps, warm, threads):
    numba.set_num_threads(threads)
    st, mats, walls = geosim_setup(scene)
    sol = dem.DESolver(st, mats, walls, dt=scene["dt"], gravity=scene["gravity"],
                       skin=scene["skin"], parallel=threads > 1)
    sol.step(warm)
    b0 = sol.nl.n_builds
    t0 = time.perf_counter()
    sol.step(steps)
    wall = time.perf_counter() - t0
    pairs = sol.nl.n_pairs / st.n_active
    return dict(wall=wall, rebuilds=sol.nl.n_builds - b0, candidates_per_sphere=pairs,
                ke=dem.kinetic_energy(st), chunks=sol.nl.n_chunks,
                leftover=int(sol.nl.leftover.shape[0]))


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--n0", type=int, default=6250)
    ap.add_argument("--dep-steps", type=int, default=16000)
    ap.add_argument("--tiles", type=int, nargs="+", default=[2, 8])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--warm", type=int, default=300)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--rolling", action="store_true")
    ap.add_argument("--skip-deposition", action="store_true",
                    help="no YADE deposition (physics comparison) this run")
    ap.add_argument("--reuse-deposition", action="store_true",
                    help="load geosim's settled packing from the last run with the same n0")
    ap.add_argument("--no-yade", action="store_true", help="time geosim only (scaling runs)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    report = dict(command=" ".join(sys.argv), deposition=None, dense=[])
    scene = deposition_scene(a.n0, rolling=a.rolling)
    r_mean = 0.01
    cache = os.path.join(tempfile.gettempdir(), f"geosim_dep_{a.n0}_{a.dep_steps}.npz")
    # ---------------------------------------------------------------- deposition
    numba.set_num_threads(1)
    if a.reuse_deposition and os.path.exists(cache):
        g_pos = np.load(cache)["pos"]
        a.skip_deposition = True
        print("reusing", cache, flush=True)
    else:
        g_pos = None
    st, mats, walls = geosim_setup(scene, g_pos)
    sol = dem.DESolver(st, mats, walls, dt=scene["dt"], gravity=scene["gravity"],
                       skin=scene["skin"], parallel=False)
    t0 = time.perf_counter()
    sol.step(a.dep_steps if g_pos is None else 0)
    g_wall = time.perf_counter() - t0
    order = np.argsort(st.ids)
    g_pos = st.pos[order]
    np.savez(cache, pos=g_pos)
    g_phys = physics(g_pos, np.asarray(scene["radius"]), scene["side"], scene["side"], r_mean)
    sol.compute_forces()
    g_phys["unbalanced"] = dem.unbalanced_force(st, mats, sol.nl, walls, scene["gravity"])
    g_phys["wall"] = g_wall
    print("geosim deposition", g_phys, flush=True)
    if not a.skip_deposition:
        y = run_yade(scene, "dep", a.dep_steps, 0, 1)
        y_phys = physics(y["pos"], y["radius"], scene["side"], scene["side"], r_mean)
        y_phys["unbalanced"] = float(y["unbalanced"])
        y_phys["wall"] = float(y["wall"])
        print("yade deposition", y_phys, flush=True)
        report["deposition"] = dict(n=a.n0, steps=a.dep_steps, geosim=g_phys, yade=y_phys,
                                    porosity_diff=g_phys["porosity"] - y_phys["porosity"],
                                    coordination_ratio=g_phys["coordination"]
                                    / y_phys["coordination"])
        print("deposition", report["deposition"], flush=True)
    # ---------------------------------------------------------------- dense loop
    for tile in a.tiles:
        reps = {1: (1, 1), 2: (2, 1), 4: (2, 2), 8: (4, 2), 16: (4, 4), 32: (8, 4)}[tile]
        p, r, size = mirror_tile(g_pos, scene["radius"], scene["side"], (*reps, 1))
        sc = dict(scene)
        sc.update(pos=p.tolist(), radius=r.tolist(), n=len(r), side_x=float(size[0]),
                  side_y=float(size[1]))
        for th in a.threads:
            g = geosim_time(sc, a.steps, a.warm, th)
            row = dict(n=len(r), threads=th, rolling=a.rolling,
                       geosim_psps=len(r) * a.steps / g["wall"], geosim=g)
            if not a.no_yade:
                y = run_yade(sc, "dense", a.steps, a.warm, th)
                row["yade_psps"] = len(r) * a.steps / float(y["wall"])
                row["yade_interactions_per_sphere"] = float(y["n_interactions"]) / len(r)
                row["ratio"] = row["geosim_psps"] / row["yade_psps"]
            print("dense", row, flush=True)
            report["dense"].append(row)
            if a.json:
                with open(a.json, "w") as f:
                    json.dump(report, f, indent=1, default=float)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(report, f, indent=1, default=float)


if __name__ == "__main__":
    main()
