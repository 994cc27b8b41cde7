"""Same-run A/B timing of two geosim source trees on the settled packing of ``geosim bench dem``.

    python benchmarks/dem/ab_dem.py --base /tmp/dem_base --new . --sizes 50000 --threads 2

Each tree runs in a worker process of its own (``PYTHONPATH`` = the tree, the given thread
count); both load the same scene and step in lock step, window by window, the parent
letting only one of them run at a time and alternating which goes first (A B B A ...).
On a machine shared with other jobs the load changes from second to second, so each
window pair is timed within the same few seconds, and the figures reported are the ratio
of the best windows and the median ratio of the pairs. After the last window the end
states are compared (largest position difference; 0 means bitwise-identical trajectories).
Each window's CPU time (``time.process_time`` of the worker) is reported too: on one
thread it is the time the code really ran, whatever share of a core the other jobs left
it; on two threads it also counts the threads' waiting, so there the wall time is the
measure.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _worker(scene_path: str, rolling: bool) -> None:
    import numba

    import geosim
    import geosim.dem as dem
    from geosim.bench.dem import ROLLING, DemParams, geosim_materials

    d = np.load(scene_path)
    p = DemParams(young=float(d["young"]), stiffness_ratio=float(d["stiffness_ratio"]),
                  friction_deg=float(d["friction_deg"]), density=float(d["density"]),
                  damping=float(d["damping"]))
    mats = geosim_materials(p, rolling)
    st = dem.make_state(d["pos"], d["radius"], mats)
    st.vel[:] = d["vel"]
    dt = float(d["dt"]) * (ROLLING["dt_factor"] if rolling else 1.0)
    walls = dem.box_walls([0, 0, 0], [float(d["side_x"]), float(d["side_y"]),
                                      float(d["height"])], top=False)
    threads = numba.get_num_threads()
    parallel = {"on": True, "off": False}.get(os.environ.get("AB_PARALLEL", ""), threads > 1)
    sol = dem.DESolver(st, mats, walls, dt=dt, gravity=tuple(d["gravity"]),
                       skin=float(d["skin"]), parallel=parallel)
    spent = [0.0]
    update = sol.update_neighbours

    def timed_update():  # the rebuilds' share of a window (build and time-step check)
        t0 = time.perf_counter()
        r = update()
        spent[0] += time.perf_counter() - t0
        return r

    sol.update_neighbours = timed_update
    print(json.dumps(dict(ready=True, file=geosim.__file__, threads=threads,
                          parallel=sol.parallel)), flush=True)
    for line in sys.stdin:
        cmd = line.split()
        if cmd[0] == "step":
            b0 = sol.nl.n_builds
            spent[0] = 0.0
            c0 = time.process_time()
            t0 = time.perf_counter()
            sol.step(int(cmd[1]))
            t = time.perf_counter() - t0
            cpu = time.process_time() - c0
            print(json.dumps(dict(t=t, cpu=cpu, rebuild_t=spent[0],
                                  rebuilds=sol.nl.n_builds - b0)), flush=True)
        elif cmd[0] == "dump":
            order = np.argsort(st.ids)
            np.savez(cmd[1], pos=st.pos[order], vel=st.vel[order], angvel=st.angvel[order])
            print(json.dumps(dict(done=True)), flush=True)
        else:
            break


class Worker:
    def __init__(self, tree: str, threads: int, scene: str, rolling: bool, parallel: str = ""):
        env = dict(os.environ)
        env["AB_PARALLEL"] = parallel
        env["PYTHONPATH"] = str(Path(tree).resolve())
        for k in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
            env[k] = str(threads)
        cmd = [sys.executable, __file__, "--worker", scene] + (["--rolling"] if rolling else [])
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True, env=env, cwd=tempfile.gettempdir())
        self.info = self._read()

    def _read(self) -> dict:
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError("worker died")
        return json.loads(line)

    def ask(self, cmd: str) -> dict:
        self.proc.stdin.write(cmd + "\n")
        self.proc.stdin.flush()
        return self._read()

    def close(self) -> None:
        self.proc.stdin.write("quit\n")
        self.proc.stdin.flush()
        self.proc.wait()


def ab(base: str, new: str, n_target: int, threads: int, windows: int, steps: int, warm: int,
       rolling: bool = False, parallel_a: str = "", parallel_b: str = "", say=print) -> dict:
    from geosim.bench.dem import DemParams, mirror_tile, save_scene, settle, tile_counts

    p = DemParams()
    settled = settle(5000, 20_000, p)
    scene = mirror_tile(settled, tile_counts(n_target, 5000))
    n = len(scene["radius"])
    with tempfile.TemporaryDirectory() as tmp:
        sp = str(Path(tmp) / "scene.npz")
        save_scene(sp, scene, p)
        a = Worker(base, threads, sp, rolling, parallel_a)
        b = Worker(new, threads, sp, rolling, parallel_b)
        say(f"A = {a.info['file']} (parallel kernels: {a.info['parallel']})  B = "
            f"{b.info['file']} (parallel kernels: {b.info['parallel']})  threads {threads}, "
            f"n = {n}")
        a.ask(f"step {warm}")
        b.ask(f"step {warm}")
        ta, tb, ca, cb, ra, rb, loads = [], [], [], [], [], [], []
        sa, sb, ua, ub = [], [], [], []  # stepping time without rebuilds; rebuild time
        for w in range(windows):
            loads.append(os.getloadavg()[0])
            order = (a, b) if w % 2 == 0 else (b, a)
            res = {id(x): x.ask(f"step {steps}") for x in order}
            ta.append(res[id(a)]["t"])
            tb.append(res[id(b)]["t"])
            ca.append(res[id(a)]["cpu"])
            cb.append(res[id(b)]["cpu"])
            ua.append(res[id(a)]["rebuild_t"])
            ub.append(res[id(b)]["rebuild_t"])
            sa.append(ta[-1] - ua[-1])
            sb.append(tb[-1] - ub[-1])
            ra.append(res[id(a)]["rebuilds"])
            rb.append(res[id(b)]["rebuilds"])
            say(f"  window {w}: A {ta[-1] * 1e3 / steps:7.2f} ms/step ({ra[-1]} rebuilds, "
                f"{ua[-1] * 1e3:.0f} ms)  B {tb[-1] * 1e3 / steps:7.2f} ms/step ({rb[-1]} "
                f"rebuilds, {ub[-1] * 1e3:.0f} ms)"
                f"  A/B {ta[-1] / tb[-1]:.3f} (CPU time {ca[-1] / cb[-1]:.3f})"
                f"  load {loads[-1]:.2f}")
        a.ask(f"dump {tmp}/a.npz")
        b.ask(f"dump {tmp}/b.npz")
        ea, eb = np.load(f"{tmp}/a.npz"), np.load(f"{tmp}/b.npz")
        dpos = float(np.max(np.abs(ea["pos"] - eb["pos"])))
        a.close()
        b.close()
    ratios = np.array(ta) / np.array(tb)
    out = dict(n=n, threads=threads, steps=steps, windows=windows, rolling=rolling,
               parallel_a=a.info["parallel"], parallel_b=b.info["parallel"],
               best_a_ms=min(ta) * 1e3 / steps, best_b_ms=min(tb) * 1e3 / steps,
               best_ratio=min(ta) / min(tb), median_pair_ratio=float(np.median(ratios)),
               mps_a=n * steps / min(ta) / 1e6, mps_b=n * steps / min(tb) / 1e6,
               best_cpu_ratio=min(ca) / min(cb),
               best_step_ratio=min(sa) / min(sb),
               median_step_pair_ratio=float(np.median(np.array(sa) / np.array(sb))),
               rebuild_ms_a=sum(ua) * 1e3 / max(1, sum(ra)),
               rebuild_ms_b=sum(ub) * 1e3 / max(1, sum(rb)),
               median_cpu_pair_ratio=float(np.median(np.array(ca) / np.array(cb))),
               rebuilds_a=sum(ra), rebuilds_b=sum(rb), max_pos_diff=dpos,
               load_min=min(loads), load_max=max(loads))
    say(f"n={n} threads={threads}: best A {out['best_a_ms']:.2f} ms/step "
        f"({out['mps_a']:.2f} M/s), best B {out['best_b_ms']:.2f} ms/step "
        f"({out['mps_b']:.2f} M/s); speed-up B over A: best {out['best_ratio']:.3f}, "
        f"median of pairs {out['median_pair_ratio']:.3f}; CPU time: best "
        f"{out['best_cpu_ratio']:.3f}, median {out['median_cpu_pair_ratio']:.3f}; stepping "
        f"without rebuilds: best {out['best_step_ratio']:.3f}, median "
        f"{out['median_step_pair_ratio']:.3f}; per rebuild {out['rebuild_ms_a']:.0f} -> "
        f"{out['rebuild_ms_b']:.0f} ms; "
        f"max |dpos| {dpos:.3e} m; "
        f"load {out['load_min']:.2f}-{out['load_max']:.2f}")
    return out


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--worker":
        _worker(sys.argv[2], "--rolling" in sys.argv)
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", required=True, help="tree holding the baseline geosim/")
    ap.add_argument("--new", default=".", help="tree holding the new geosim/")
    ap.add_argument("--sizes", default="50000")
    ap.add_argument("--threads", default="2")
    ap.add_argument("--windows", type=int, default=8)
    ap.add_argument("--steps", type=int, default=0, help="steps per window (0: 2e6/n)")
    ap.add_argument("--warm", type=int, default=50)
    ap.add_argument("--rolling", action="store_true")
    ap.add_argument("--parallel-a", default="", choices=["", "on", "off"],
                    help="force A's DESolver(parallel=...); default: threads > 1")
    ap.add_argument("--parallel-b", default="", choices=["", "on", "off"])
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    outs = []
    for n in [int(s) for s in args.sizes.split(",")]:
        for th in [int(t) for t in args.threads.split(",")]:
            steps = args.steps or max(10, int(2e6 / n))
            outs.append(ab(args.base, args.new, n, th, args.windows, steps, args.warm,
                           args.rolling, args.parallel_a, args.parallel_b))
    if args.json:
        Path(args.json).write_text(json.dumps(outs, indent=1))


if __name__ == "__main__":
    main()
