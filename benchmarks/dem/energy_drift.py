"""Energy drift of the undamped, confined 27-sphere lattice of the verification test
``test_energy_drift_undamped_at_0_9_of_stable_step`` (docs/validation_dem.md, Known limits).

    python benchmarks/dem/energy_drift.py --friction 80 --fraction 0.9 --amplitude 1e-5
    python benchmarks/dem/energy_drift.py --friction 80 --trapezoidal --seed 1
    python benchmarks/dem/energy_drift.py --trapezoidal --checks 1 --seed 0 1 2 3 4 5 6 7
    python benchmarks/dem/energy_drift.py --modes

Runs for the simulated time of ``--steps`` steps at 0.9·Δt_crit (more steps at a smaller
``--fraction``) and prints the drift of the energy in motion, ``(E − E_0)/(E_0 − U_eq)``,
at ``--checks`` equally spaced times; ``E`` is the leapfrog energy averaged over 500
steps, as in the test. Each check's window takes 500 steps more, so only ``--checks 1``
follows the test's trajectory (the test's seed is 0); several ``--seed`` values run one
after the other. ``--modes`` prints instead the stable step of eq. 21 against
``2/ω_max`` of the linearised lattice (stiffness by central differences of the force
routine: one step of ``dt = 1`` from zero history at the displaced configuration).
"""

from __future__ import annotations

import argparse

import numpy as np

import geosim.dem as dem

E, R, RHO = 1e7, 0.1, 2000.0


def lattice(squeeze=0.02, seed=0, n_side=3, noise=0.0):
    """The test's lattice squeezed by ``squeeze·2R`` between six walls, positions
    perturbed by ``noise`` (m)."""
    rng = np.random.default_rng(seed)
    g = np.arange(n_side) * 2 * R * (1 - squeeze)
    pos = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T
    gap = R * (1 - 2 * squeeze)
    walls = dem.box_walls(np.full(3, -gap), np.full(3, g[-1] + gap))
    return pos + rng.normal(scale=noise, size=pos.shape), walls, rng


def drift(friction, fraction, amplitude, steps, checks, trapezoidal, beta, seed):
    mats = dem.make_materials(E, 0.3, friction, RHO, rolling_stiffness=beta,
                              rolling_plastic=10.0 if beta else 0.0)
    pos_eq, walls_eq, _ = lattice()
    st_eq = dem.make_state(pos_eq, R, mats)
    nl_eq = dem.NeighbourList(0.2 * R, with_rolling=beta > 0)
    nl_eq.build(st_eq, walls_eq)
    u_eq = dem.elastic_energy(st_eq, mats, nl_eq, walls_eq)
    pos, walls, rng = lattice(seed=seed, noise=amplitude)
    st = dem.make_state(pos, R, mats, vel=rng.normal(scale=10 * amplitude, size=pos.shape))
    nl = dem.NeighbourList(0.2 * R)
    nl.build(st, walls)
    dt = fraction * dem.critical_time_step(st, mats, nl, walls)
    sol = dem.DESolver(st, mats, walls, dt=dt, gravity=(0, 0, 0), trapezoidal=trapezoidal)

    def window(n=500):
        e = []
        for _ in range(n):
            sol.update_neighbours()
            sol.compute_forces()
            u = dem.elastic_energy(st, mats, sol.nl, walls)
            v0, w0 = st.vel.copy(), st.angvel.copy()
            sol.advance()
            e.append(u + 0.5 * np.sum(st.mass[:, None] * v0 * st.vel)
                     + 0.5 * np.sum(st.inertia[:, None] * w0 * st.angvel))
        return np.mean(e)

    e0 = window()
    n = int(round(steps * 0.9 / fraction))
    out = []
    for _ in range(checks):
        sol.step(n // checks)
        out.append((window() - e0) / (e0 - u_eq))
    return n, out


def modes():
    mats = dem.make_materials(E, 0.3, 80.0, RHO)
    pos, walls, _ = lattice()
    st = dem.make_state(pos, R, mats)
    nl = dem.NeighbourList(0.2 * R)
    nl.build(st, walls)  # may reorder the spheres
    x0 = st.pos.copy()
    n = st.n

    def force(x):
        st.pos[:] = x0 + x[:, :3]
        st.vel[:] = x[:, :3]
        st.angvel[:] = x[:, 3:]
        nl.hist_s[:] = 0.0
        nl.wall_hist_s[:] = 0.0
        st.force[:] = 0.0
        st.torque[:] = 0.0
        dem.add_sphere_forces(st, mats, nl, 1.0)
        dem.add_wall_forces(st, mats, nl, walls, 1.0)
        return np.hstack([st.force, st.torque]).ravel()

    h = 1e-9
    k = np.zeros((6 * n, 6 * n))
    for c in range(6 * n):
        x = np.zeros(6 * n)
        x[c] = h
        fp = force(x.reshape(n, 6))
        x[c] = -h
        k[:, c] = -(fp - force(x.reshape(n, 6))) / (2 * h)
    m = np.hstack([np.repeat(st.mass[:, None], 3, 1), np.repeat(st.inertia[:, None], 3, 1)])
    s = 1 / np.sqrt(m.ravel())
    lam, vec = np.linalg.eigh(s[:, None] * 0.5 * (k + k.T) * s[None, :])
    st.pos[:] = x0
    dtc = dem.critical_time_step(st, mats, nl, walls)
    top = vec[:, -1].reshape(n, 6)
    print(f"asymmetry {np.abs(k - k.T).max() / np.abs(k).max():.1e}; smallest eigenvalue "
          f"{lam[0]:.3e} 1/s2; dt_crit (eq. 21) {dtc:.4e} s; 2/w_max {2 / np.sqrt(lam[-1]):.4e} s;"
          f" w_max dt at 0.9 dt_crit {0.9 * dtc * np.sqrt(lam[-1]):.3f} (limit 2); top mode "
          f"{(top[:, :3] ** 2).sum():.0%} translation")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--friction", type=float, default=80.0, help="degrees")
    ap.add_argument("--fraction", type=float, default=0.9, help="dt / dt_crit")
    ap.add_argument("--amplitude", type=float, default=1e-5,
                    help="position noise, m (velocities 10/s times it)")
    ap.add_argument("--steps", type=int, default=100_000, help="steps at 0.9 dt_crit")
    ap.add_argument("--checks", type=int, default=4)
    ap.add_argument("--trapezoidal", action="store_true")
    ap.add_argument("--rolling", type=float, default=0.0, help="beta (eta = 10: elastic)")
    ap.add_argument("--seed", type=int, nargs="+", default=[0])
    ap.add_argument("--modes", action="store_true")
    a = ap.parse_args()
    if a.modes:
        modes()
        return
    for seed in a.seed:
        n, out = drift(a.friction, a.fraction, a.amplitude, a.steps, a.checks, a.trapezoidal,
                       a.rolling, seed)
        print(f"friction {a.friction} deg, dt {a.fraction} dt_crit, amplitude {a.amplitude:g} m, "
              f"{'trapezoidal' if a.trapezoidal else 'default'} increments, rolling {a.rolling}, "
              f"seed {seed}, {n} steps: drift " + " ".join(f"{x:.3e}" for x in out), flush=True)

if __name__ == "__main__":
    main()
