"""FE benchmark (not a test): element update rates, time to converge, DR against spsolve.

Usage::

    python benchmarks/bench_fem.py            # everything
    python benchmarks/bench_fem.py rates      # element updates per second, 1 and 2 threads
    python benchmarks/bench_fem.py beam       # beam 8x8x40 to 1e-5
    python benchmarks/bench_fem.py block [n]  # n^3 block (default 32: 107k DOF), DR vs spsolve

Ratios are measured in one process; peak memory (VmHWM of /proc/self/status, which exec
resets, unlike ru_maxrss) of each solver in its own child process, started before the
parent has solved anything, so neither inherits the other's peak.
"""

from __future__ import annotations

import resource
import subprocess
import sys
import time

import numba
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from geosim.fem import BoundaryConditions, Material, build_model, internal_forces, new_state, solve
from geosim.fem.model import set_initial_stress
from geosim.mesh.structured import box_hex8


def rates(n=(40, 40, 20), calls=30):
    mesh = box_hex8(n, (40.0, 40.0, 20.0))
    rng = np.random.default_rng(0)
    ua = rng.normal(0, 1e-3, (mesh.n_nodes, 3))
    ub = rng.normal(0, 1e-3, (mesh.n_nodes, 3))
    out = []
    for name, mat in (("elastic", Material(E=50e6, nu=0.3)),
                      ("mohr_coulomb", Material(E=50e6, nu=0.3, kind="mohr_coulomb", c=5e3, phi=30, psi=10))):
        model = build_model(mesh, [mat])
        st = new_state(model)
        set_initial_stress(model, st, np.array([-50e3, -50e3, -100e3, 0, 0, 0]))
        f = np.zeros((mesh.n_nodes, 3))
        for threads in (1, 2):
            numba.set_num_threads(threads)
            st.u[:] = ua
            internal_forces(model, st, f)
            t0 = time.perf_counter()
            for k in range(calls):
                st.u[:] = ua if k % 2 else ub  # a strain increment every call
                internal_forces(model, st, f)
            dt = time.perf_counter() - t0
            plastic = float(np.mean(np.abs(st.hex_epv) > 0))
            out.append((name, threads, model.hex.n * calls / dt, plastic))
            print(f"rate {name:13s} threads={threads}: {model.hex.n * calls / dt:.3e} element "
                  f"updates/s ({model.hex.n} elements, plastic fraction {plastic:.2f})", flush=True)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return out


def beam():
    from geosim.fem.cases import run_beam

    for threads in (1, 2):
        numba.set_num_threads(threads)
        r = run_beam((40, 8, 8), tol=1e-5)
        print(f"beam 8x8x40 threads={threads}: {r['steps']} steps, {r['wall']:.2f} s, error "
              f"{100 * r['error']:+.2f} %", flush=True)


def _block(n):
    mesh = box_hex8((n, n, n), (1.0, 1.0, 1.0))
    model = build_model(mesh, [Material(E=30e6, nu=0.3)])
    bc = BoundaryConditions.empty(model).fix("zmin").pressure("zmax", 1e4)
    bc.point_load("xmax", (2e2, 0.0, 0.0))
    return mesh, model, bc


def _assemble(model):
    """Global K of the uniform block: one element matrix (probed) scattered to all elements."""
    one = box_hex8((1, 1, 1), tuple(np.ptp(model.mesh.nodes[model.hex.conn[0]], axis=0)))
    m1 = build_model(one, [Material(E=30e6, nu=0.3)])
    s1 = new_state(m1)
    ke = np.zeros((24, 24))
    f = np.zeros((8, 3))
    for j in range(24):
        s1 = new_state(m1)
        s1.u.reshape(-1)[j] = 1.0
        internal_forces(m1, s1, f)
        ke[:, j] = f.reshape(-1)
    # ke is in the one-element mesh's node numbering: reorder to element-local order
    loc = (3 * m1.hex.conn[0][:, None] + np.arange(3)).ravel()
    ke = ke[np.ix_(loc, loc)]
    dofs = (3 * model.hex.conn[:, :, None] + np.arange(3)).reshape(len(model.hex.conn), 24)
    rows = np.repeat(dofs, 24, axis=1).ravel()
    cols = np.tile(dofs, (1, 24)).ravel()
    vals = np.tile(ke.ravel(), len(dofs))
    n = 3 * model.n_nodes
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))


def direct(n):
    mesh, model, bc = _block(n)
    t0 = time.perf_counter()
    K = _assemble(model)
    free = ~bc.fixed.ravel()
    Kf = K[free][:, free].tocsc()
    u = spla.spsolve(Kf, bc.f_ext.ravel()[free])
    dt = time.perf_counter() - t0
    full = np.zeros(3 * model.n_nodes)
    full[free] = u
    return dt, full.reshape(-1, 3)


def relax(n, tol=1e-5):
    mesh, model, bc = _block(n)
    st = new_state(model)
    t0 = time.perf_counter()
    r = solve(model, st, bc, tol=tol, tol_ke=1e-8, max_steps=100_000)
    return time.perf_counter() - t0, st.u, r


def _peak_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def block(n=32):
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    for part in ("relax", "direct"):
        out = subprocess.run([sys.executable, __file__, "_mem", part, str(n)], capture_output=True,
                             text=True, check=True).stdout.strip()
        print(f"block {n}^3 peak memory {part}: {out}", flush=True)
    relax(4)  # compile
    t_dr, u_dr, r = relax(n)
    t_sp, u_sp = direct(n)
    err = np.abs(u_dr - u_sp).max() / np.abs(u_sp).max()
    print(f"block {n}^3 ({3 * (n + 1) ** 3} DOF): DR {t_dr:.2f} s ({r.steps} steps, converged "
          f"{r.converged}), spsolve {t_sp:.2f} s (assembly included), ratio DR/direct "
          f"{t_dr / t_sp:.2f}; max |u_DR - u_direct| / max |u| = {err:.2e}", flush=True)


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "all"
    if what == "_mem":
        part, n = sys.argv[2], int(sys.argv[3])
        base = _peak_mb()
        t0 = time.perf_counter()
        (relax if part == "relax" else direct)(n)
        print(f"{_peak_mb():.0f} MB peak (VmHWM; {base:.0f} MB after imports), "
              f"{time.perf_counter() - t0:.1f} s")
        sys.exit(0)
    if what in ("all", "rates"):
        rates()
    if what in ("all", "beam"):
        beam()
    if what in ("all", "block"):
        block(int(sys.argv[2]) if len(sys.argv) > 2 else 32)
