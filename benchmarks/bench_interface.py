"""Cost of the sphere-facet interface per step against the DE step, bed-on-plate scene.

Settles the 2,420-sphere bed of ``tests/stability/test_coupled_bed.py`` for ``--settle``
coupled steps, then times, on the same state: the fused DE step (``DESolver.step``), the DE
force pass alone, and one ``interface_forces`` call. Prints contact counts and the ratio.

Usage: ``python benchmarks/bench_interface.py [--settle 8000] [--repeat 200]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "stability"))


def main() -> None:
    from test_coupled_bed import bed_on_plate

    from geosim.interface import interface_forces

    ap = argparse.ArgumentParser()
    ap.add_argument("--settle", type=int, default=8000)
    ap.add_argument("--repeat", type=int, default=200)
    a = ap.parse_args()
    loop = bed_on_plate()
    loop.run(1e-9, 1e-9, a.settle, check_every=100)
    s, de, itf, fe = loop.de.state, loop.de, loop.interface, loop.fe
    x = fe.model.mesh.nodes + fe.state.u
    n = a.repeat
    t0 = time.perf_counter()
    for _ in range(n):
        de.compute_forces()
        s.force[:] = 0.0
        s.torque[:] = 0.0
    t_f = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for _ in range(n):
        interface_forces(itf, x, fe.state.v, s.pos, s.vel, s.angvel, s.radius, s.material,
                         s.active, de.materials, loop.dt, s.force, s.torque, loop._f_add)
        s.force[:] = 0.0
        s.torque[:] = 0.0
        loop._f_add[:] = 0.0
    t_i = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    de.step(n)
    t_d = (time.perf_counter() - t0) / n
    print(f"spheres {s.n}, sphere-sphere candidate pairs {de.nl.pair_i.shape[0]}, "
          f"sphere-facet contacts {itf.n_contacts} (candidates {itf.cand_facet.shape[0]})")
    print(f"DE fused step {t_d * 1e3:.3f} ms, DE force pass {t_f * 1e3:.3f} ms, "
          f"interface call {t_i * 1e3:.3f} ms, interface / DE step = {t_i / t_d:.3f}")


if __name__ == "__main__":
    main()
