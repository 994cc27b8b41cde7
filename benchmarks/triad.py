"""Memory bandwidth of this machine: the STREAM triad ``a = b + s·c`` in Numba.

Usage (from the repository root, on a quiet machine)::

    python benchmarks/triad.py --mib 512 --repeats 10 --threads 1 2

Three float64 arrays of ``--mib`` MiB each (well past every cache); one triad moves
24 bytes per element (two reads, one write; the write-allocate read is not counted, as in
STREAM). Prints and returns the best of ``--repeats`` runs, in GB/s (1e9 bytes/s), per
thread count. The DE step's fraction of this bound is its particle-steps per second times
its bytes per particle-step over the triad figure (docs/performance_dem.md).
"""

from __future__ import annotations

import argparse
import json
import time

import numba
import numpy as np
from numba import njit, prange


@njit(parallel=True, cache=True)
def _triad(a, b, c, s):
    for i in prange(a.shape[0]):
        a[i] = b[i] + s * c[i]


def triad(mib: int = 512, repeats: int = 10, threads: int = 1) -> float:
    """Best triad bandwidth in GB/s with ``threads`` Numba threads."""
    numba.set_num_threads(threads)
    n = mib * 2**20 // 8
    a, b, c = np.zeros(n), np.ones(n), np.full(n, 2.0)
    _triad(a, b, c, 3.0)  # compile, and touch every page
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        _triad(a, b, c, 3.0)
        best = min(best, time.perf_counter() - t0)
    assert a[0] == 7.0 and a[-1] == 7.0
    return 24.0 * n / best / 1e9


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mib", type=int, default=512)
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    a = ap.parse_args(argv)
    out = {"mib_per_array": a.mib, "repeats": a.repeats,
           "gb_per_s": {str(t): round(triad(a.mib, a.repeats, t), 2) for t in a.threads}}
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
