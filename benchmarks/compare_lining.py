"""Lining forces of two runs side by side, section by section (crown and spring line).

    python benchmarks/compare_lining.py FE_RUN/results.nc COUPLED_RUN/results.nc [--stage line]

For each section of the first run (the second's nearest section is taken): crown (0°) and
spring-line (mean of 90° and 270°) moment and thrust of both runs, and the second's
relative difference. Used for the FE-only against coupled comparison in docs/validation.md.
"""

from __future__ import annotations

import argparse

import numpy as np
import xarray as xr


def crown_and_spring(ds: xr.Dataset, stage: str) -> xr.Dataset:
    """Crown and spring-line moment (kN·m/m) and thrust (kN/m) per section at ``stage``."""
    m = ds["lining_moment"].sel(stage=stage) / 1e3
    n = ds["lining_thrust"].sel(stage=stage) / 1e3

    def spring(v):
        return 0.5 * (v.sel(angle=90.0, method="nearest") + v.sel(angle=270.0, method="nearest"))

    return xr.Dataset({"crown_M": m.sel(angle=0.0, method="nearest"), "spring_M": spring(m),
                       "crown_N": n.sel(angle=0.0, method="nearest"), "spring_N": spring(n)})


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("first")
    ap.add_argument("second")
    ap.add_argument("--stage", default="line")
    a = ap.parse_args(argv)
    one = crown_and_spring(xr.open_dataset(a.first), a.stage)
    two = crown_and_spring(xr.open_dataset(a.second), a.stage)
    two = two.sel(section=one["section"].values, method="nearest")
    names = ("crown_M", "spring_M", "crown_N", "spring_N")
    print("| section y (m) | " + " | ".join(f"{k}: first, second (diff)" for k in names) + " |")
    print("| --- |" + " --- |" * len(names))
    for i, y in enumerate(one["section"].values):
        cells = []
        for k in names:
            p, q = float(one[k][i]), float(two[k][i])
            rel = (q - p) / p if p else np.nan  # + when the second is larger in magnitude
            cells.append(f"{p:.3g}, {q:.3g} ({100 * rel:+.1f} %)")
        print(f"| {y:.2f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
