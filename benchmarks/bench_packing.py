"""Flipping against direct generation (issue 6). Prints one table; record it in docs/packing.md.

    python benchmarks/bench_packing.py [--sizes 50000 200000 500000] [--direct 1000 2000 4000]
                                       [--no-seams]

Flipping: one sample (``--sample`` spheres) generated and compacted, with its seam spheres
(``Sample.flip_set``, as the zones flip it; ``--no-seams``: the walled sample alone), tiled
over a box of kx·ky·kz whole 2L blocks (N ≈ 8·kx·ky·kz·n_sample, closest to the requested
N), the seam spheres straddling that box left out, relaxed briefly (``--relax`` steps).
The time includes the sample and its seam spheres. Direct generation compacts all
N spheres with the same method; it is measured at the ``--direct`` sizes and extrapolated
to N with the fitted power law ``t = a·N^b`` (direct generation of 5e5 spheres would take
hours on this machine); the table marks extrapolated numbers.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from geosim.packing.flip import block_box, tile, trim_box
from geosim.packing.relax import box_porosity, coordination, max_overlap, relax, slab_profile
from geosim.packing.sample import SampleSpec, make_sample

BASE = dict(radius_mean=0.065, radius_spread=0.2, porosity=0.43, stress=100e3, seed=2011)


def flipped(sample, n_target: int, relax_steps: int, seams: bool = True):
    """Cube holding ~n_target spheres, built from ``sample``; returns figures."""
    t0 = time.perf_counter()
    c0 = time.process_time()
    # a cube of whole 2L blocks (8 samples each) holding about n_target spheres
    t = n_target / (8 * sample.n)
    combos = [(a, b, c) for a in range(1, 9) for b in range(1, a + 1) for c in range(1, b + 1)]
    k = min(combos, key=lambda abc: (abs(np.prod(abc) - t) / t, abc[0] - abc[2]))
    lo, hi = np.zeros(3), 2 * sample.edge * np.array(k, float)
    blo, bhi = block_box(sample.edge, lo, hi)
    p, r = tile(*sample.flip_set(seams), sample.edge, blo, bhi)
    inside = trim_box(p, r, blo, bhi)  # seam spheres on the box's faces straddle it
    p, r = p[inside], r[inside]
    t_tile = time.perf_counter() - t0
    from geosim.packing.flip import Packing

    pk = Packing(p, r, 0)
    pk, rep = relax(pk, 0.75e9, 0.02, 35.0, 3070.0, max_steps=relax_steps, box=(blo, bhi))
    keep = trim_box(pk.position, pk.radius, lo, hi)
    out = pk.select(keep)
    t = time.perf_counter() - t0
    return out, (lo, hi), dict(time_tile=t_tile, time_relax=rep.wall_time, time=t,
                               cpu=time.process_time() - c0, n_relaxed=pk.n,
                               unbalanced=rep.unbalanced)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[50_000, 200_000, 500_000])
    ap.add_argument("--direct", type=int, nargs="+", default=[1000, 2000, 4000])
    ap.add_argument("--sample", type=int, default=2000)
    ap.add_argument("--relax", type=int, default=200)
    ap.add_argument("--no-seams", action="store_true",
                    help="flip the walled sample without its seam spheres")
    a = ap.parse_args()

    # CPU seconds (all threads) beside the wall time: on a shared machine the wall time
    # waits for other jobs, and with NUMBA_NUM_THREADS=1 the CPU time is the quiet wall time
    direct, direct_cpu = [], []
    for n in a.direct:
        c0 = time.process_time()
        s = make_sample(SampleSpec(n_spheres=n, **BASE))
        direct.append((n, s.wall_time, s.steps))
        direct_cpu.append(time.process_time() - c0)
        print(f"direct  n={n:>7d}  {s.wall_time:8.1f} s ({direct_cpu[-1]:.1f} s CPU)  "
              f"{s.steps} steps  porosity {s.porosity:.4f}  Z {s.coordination:.3f}", flush=True)
    nn = np.log([d[0] for d in direct])
    tt = np.log([d[1] for d in direct])
    b, loga = np.polyfit(nn, tt, 1)
    print(f"direct fit: t = {math.exp(loga):.3g} * N^{b:.3f} s", flush=True)
    bc, logac = np.polyfit(nn, np.log(direct_cpu), 1)
    print(f"direct fit, CPU: t = {math.exp(logac):.3g} * N^{bc:.3f} s", flush=True)

    t0 = time.perf_counter()
    c0 = time.process_time()
    sample = make_sample(SampleSpec(n_spheres=a.sample, **BASE))
    t_compact = time.perf_counter() - t0
    n_seam = 0 if a.no_seams else len(sample.seam_set()[1])  # computed once, then kept
    t_sample = time.perf_counter() - t0
    c_sample = time.process_time() - c0
    print(f"sample  n={sample.n}  {t_sample:.1f} s (compaction {t_compact:.1f} s, "
          f"{n_seam} seam spheres {t_sample - t_compact:.1f} s)  porosity "
          f"{sample.porosity:.4f} (as flipped {sample.flip_porosity:.4f})  "
          f"Z(walls) {sample.coordination:.3f}  max overlap {sample.max_overlap:.4%}",
          flush=True)
    print("| N | flipping (s) | of which sample / tile / relax (s) | direct (s) | ratio | "
          "flipping, CPU (s) | direct, CPU (s) | ratio, CPU | "
          "porosity | seam slab 2d (min..max) | seam slab 1d (max) | max overlap | Z core |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n in a.sizes:
        pk, (lo, hi), f = flipped(sample, n, a.relax, seams=not a.no_seams)
        total = t_sample + f["time"]
        measured = [d for d in direct if d[0] == pk.n]
        t_direct = measured[0][1] if measured else math.exp(loga) * pk.n**b
        tag = "" if measured else " (extrap.)"
        cpu = c_sample + f["cpu"]
        cpu_direct = (direct_cpu[[d[0] for d in direct].index(pk.n)] if measured
                      else math.exp(logac) * pk.n**bc)
        por = box_porosity(pk, lo, hi)
        L = sample.edge
        seams = np.arange(1, int(round(hi[0] / L))) * L
        d = 2 * BASE["radius_mean"]
        core_lo, core_hi = lo + 2 * d, hi - 2 * d
        prof2 = slab_profile(pk, 0, seams, 2 * d, core_lo, core_hi) - por
        prof1 = slab_profile(pk, 0, seams, d, core_lo, core_hi) - por
        z = coordination(pk, region=(core_lo, core_hi))  # two diameters in from the faces
        ov = max_overlap(pk.position, pk.radius)
        print(f"| {pk.n} | {total:.1f} | {t_sample:.1f} / {f['time_tile']:.2f} / "
              f"{f['time_relax']:.1f} | {t_direct:.0f}{tag} | {t_direct / total:.1f} | "
              f"{cpu:.1f} | {cpu_direct:.0f}{tag} | {cpu_direct / cpu:.1f} | "
              f"{por:.4f} | {prof2.min():+.3f}..{prof2.max():+.3f} | {prof1.max():+.3f} | "
              f"{ov:.3%} | {z:.3f} |", flush=True)
    print(f"sample coordination (walls counted) {sample.coordination:.3f}")


if __name__ == "__main__":
    main()
