"""The void-size sweep against the same six runs made one by one (docs/sweeps.md, Figures).

1. ``geosim sweep`` of a copy of ``templates/void_size.toml`` whose sixth radius is invalid
   (-1.5 m), on a local cluster of two workers: five members finish, the sixth is reported;
2. ``geosim sweep void_size`` into the same folder: the five are skipped, the sixth runs;
3. the six radii as ordinary ``geosim run tunnel_quick --set 'stages[3].radii=[R]'`` runs,
   two at a time, one thread each (as the sweep's workers);
4. every variable of each run's results.nc against the sweep's member, bit for bit.

Usage: python benchmarks/void_sweep_check.py -o out/void_sweep_check   (about 15 minutes on
two cores). Writes report.json there and prints the comparison; exit 1 if a value differs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
RADII = [0.25, 0.5, 0.75, 1.0, 1.25, 1.5]
ONE_THREAD = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
#: Values that differ between two identical runs: how long they took.
TIMINGS = {"stage_wall_time", "stage_message"}


def geosim(*args: str, env=None) -> tuple[int, str, float]:
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "geosim.cli", *args], capture_output=True,
                       text=True, env=env)
    return p.returncode, p.stdout + p.stderr, time.perf_counter() - t0


def differences(one: xr.Dataset, member: xr.Dataset) -> dict[str, float]:
    """Variables whose values differ, with the largest difference (inf for text)."""
    out = {}
    for name in one.data_vars:
        if name in TIMINGS:
            continue
        a, b = one[name].values, member[name].values
        if a.dtype.kind in "biuf":
            a, b = a.astype(float), b.astype(float)
            if a.shape != b.shape or not np.array_equal(a, b, equal_nan=True):
                out[name] = float(np.nanmax(np.abs(a - b))) if a.shape == b.shape else np.inf
        elif a.tolist() != b.tolist():
            out[name] = np.inf
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, default=Path("out/void_sweep_check"))
    args = ap.parse_args()
    out = args.output.resolve()
    out.mkdir(parents=True, exist_ok=True)
    report: dict = {}

    bad = out / "void_size_bad.toml"
    text = (ROOT / "templates" / "void_size.toml").read_text()
    bad.write_text(text.replace('"../workflows/', f'"{ROOT}/workflows/').replace(
        "[1.5]]", "[-1.5]]"))
    rc, log, wall = geosim("sweep", str(bad), "-o", str(out / "sweep"), "--workers", "2")
    report["sweep_with_a_bad_member"] = {"exit": rc, "wall_s": wall, "failed": [
        line for line in log.splitlines() if line.startswith("failed:")]}
    print(f"1. sweep with a bad member: exit {rc}, {wall:.0f} s; "
          f"{report['sweep_with_a_bad_member']['failed']}")

    rc, log, wall = geosim("sweep", "void_size", "-o", str(out / "sweep"), "--workers", "2")
    summary = [line for line in log.splitlines() if " members: " in line and " in " in line]
    report["rerun"] = {"exit": rc, "wall_s": wall, "summary": summary[-1:]}
    print(f"2. rerun of the shipped template: exit {rc}, {wall:.0f} s; {summary[-1:]}")

    def single(r: float):
        return r, geosim("run", "tunnel_quick", "--set", f"stages[3].radii=[{r}]", "-o",
                         str(out / "single" / f"r{r}"), "-q", env=ONE_THREAD)

    with ThreadPoolExecutor(2) as pool:
        runs = list(pool.map(single, RADII))
    report["single_runs"] = {str(r): {"exit": rc, "wall_s": w} for r, (rc, _, w) in runs}
    print("3. single runs: " + ", ".join(f"R={r}: exit {rc}, {w:.0f} s"
                                          for r, (rc, _, w) in runs))

    sweep = xr.open_dataset(out / "sweep" / "sweep.nc")
    report["member_status"] = [str(s) for s in sweep.member_status.values]
    diffs = {}
    for i, r in enumerate(RADII):
        with xr.open_dataset(out / "single" / f"r{r}" / "results.nc") as one:
            member = sweep.isel(void_radius=i).drop_vars("stage", errors="ignore")
            diffs[str(r)] = differences(one.drop_vars("stage"), member)
            names = [str(s) for s in member.stage_name.values] if "stage_name" in member \
                else []
            diffs[str(r)].update({} if names == [str(s) for s in one.stage.values]
                                 else {"stage names": np.inf})
    report["differences"] = diffs
    ok = all(not d for d in diffs.values()) and report["member_status"] == ["done"] * 6
    report["all_equal"] = ok
    (out / "report.json").write_text(json.dumps(report, indent=2, default=str) + "\n")
    n_vars = len([v for v in sweep.data_vars if not v.startswith("member_")]) - len(TIMINGS)
    print(f"4. {n_vars} variables of every member against its single run: "
          + ("all equal, bit for bit" if ok else f"DIFFER: {diffs}"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
