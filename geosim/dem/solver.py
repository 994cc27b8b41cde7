"""A DE-only driver: one explicit loop of neighbour update, contact forces and integration,
run until the unbalanced-force and kinetic-energy ratios fall below tolerances.

The coupled FE–DE loop (``geosim.solver``) calls the same pieces itself:
``update_neighbours`` → ``compute_forces`` → (interface adds its forces) → ``advance``.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numba
import numpy as np

from geosim.dem._loop_kernels import LOOP_NONFINITE, LOOP_REBUILD, run_steps
from geosim.dem.contact import add_sphere_forces, add_wall_forces
from geosim.dem.integrate import check_time_step, critical_time_step, integrate
from geosim.dem.measure import kinetic_energy, unbalanced_force
from geosim.dem.neighbours import N_BLOCKS, NeighbourList
from geosim.dem.state import DEState, Materials
from geosim.dem.walls import Walls
from geosim.errors import ConfigError, StabilityError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunReport:
    """What :meth:`DESolver.run` did.

    Attributes
    ----------
    steps : int; wall_time : float, s
    converged : bool
    unbalanced : float
        Last unbalanced-force ratio (mean resultant / mean contact force).
    ke_ratio : float
        Last kinetic energy over the largest seen during the run.
    kinetic_energy : float, J
    n_removed : int
        Spheres removed for leaving the domain during the run.
    n_rebuilds : int
    particle_steps_per_s : float
        ``n_active · steps / wall_time``.
    """

    steps: int
    wall_time: float
    converged: bool
    unbalanced: float
    ke_ratio: float
    kinetic_energy: float
    n_removed: int
    n_rebuilds: int
    particle_steps_per_s: float


class DESolver:
    """Spheres, walls and their neighbour list advanced with one fixed time step.

    Parameters
    ----------
    state : DEState
    materials : Materials
    walls : Walls, optional
    dt : float, optional, s
        Time step; refused (``SolverError``) above the stable bound. Default: ``safety``
        times the bound.
    gravity : (3,) m/s²
    skin : float, optional, m
        Verlet skin; default ``0.2 ×`` the median radius.
    safety : float
        Safety factor of the default step.
    domain : (lo, hi), optional
        Spheres whose centres leave this box are deactivated and counted.
    sort_every : int
        Spatially reorder the spheres every this many neighbour rebuilds.
    parallel : bool, optional
        Use the multi-threaded kernels (``numba.set_num_threads`` sets the count).
        Default: only for 20 000 active spheres or more, where it pays.
    trapezoidal : bool, optional
        Take the shear and rolling increments of each step by the trapezoidal rule, half
        with the contact geometry of the step before (``geosim.dem.law``, module notes):
        an undamped run then keeps its energy (drift 5e-5 of the energy in motion over 1e5
        steps at 0.9 of the stable step, against 1.2e-2), at about 20 % more time per DE
        step (one thread, 50k spheres). ``False``: the whole increment with the current
        geometry, which damped runs can afford (the damping removes in a few cycles far
        more than the increments' defect adds). Default: the trapezoidal rule when no
        material has Cundall damping (the run is meant to conserve energy), the current
        geometry otherwise.
    """

    def __init__(self, state: DEState, materials: Materials, walls: Walls | None = None,
                 dt: float | None = None, gravity=(0.0, 0.0, -9.81), skin: float | None = None,
                 safety: float = 0.8, domain=None, sort_every: int = 10,
                 parallel: bool | None = None, trapezoidal: bool | None = None):
        if int(state.material.max(initial=0)) >= materials.n_mat:
            raise ConfigError("refers to a missing material", "spheres.material",
                              int(state.material.max()))
        if walls is not None and walls.n and int(walls.material.max()) >= materials.n_mat:
            raise ConfigError("refers to a missing material", "walls.material",
                              int(walls.material.max()))
        if not 0 < safety <= 1:
            raise ConfigError("must be in (0, 1]", "dem.safety", safety)
        self.state = state
        self.materials = materials
        self.walls = walls
        self.gravity = np.asarray(gravity, float).reshape(3)
        if skin is None:
            skin = 0.2 * float(np.median(state.radius))
        self.nl = NeighbourList(skin, with_rolling=materials.has_rolling,
                                sort_every=sort_every)
        self.domain = None if domain is None else tuple(np.asarray(a, float) for a in domain)
        self.n_removed = 0
        self.n_steps = 0
        self.time = 0.0
        self._remove_outside()
        self.nl.build(state, walls)
        crit = min(critical_time_step(state, materials, self.nl, walls),
                   critical_time_step(state, materials))
        if dt is None:
            dt = safety * crit
        check_time_step(float(dt), critical_time_step(state, materials, self.nl, walls))
        self.dt = float(dt)
        if parallel is None:
            parallel = numba.get_num_threads() > 1 and state.n_active >= 20000
        self.parallel = bool(parallel)
        if trapezoidal is None:
            trapezoidal = not bool(np.any(materials.damping > 0.0))
        self.trapezoidal = bool(trapezoidal)
        self._block_f = np.zeros(N_BLOCKS)
        self._no_walls = Walls(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(3), 0)

    # -------------------------------------------------------------- loop pieces
    def _remove_outside(self) -> int:
        if self.domain is None:
            return 0
        lo, hi = self.domain
        s = self.state
        out = s.active & ~np.all((s.pos >= lo) & (s.pos <= hi), axis=1)
        k = int(np.count_nonzero(out))
        if k:
            s.active[out] = False
            s.vel[out] = 0.0
            s.angvel[out] = 0.0
            self.n_removed += k
            self.nl.invalidate()
            log.info("removed %d spheres that left the domain", k)
        return k

    def deactivate(self, index) -> None:
        """Switch spheres off (void stage); they keep their data but take no part."""
        self.state.active[np.asarray(index)] = False
        self.nl.invalidate()

    def update_neighbours(self) -> bool:
        """Rebuild the neighbour list when needed; check the step against the new bound."""
        if not self.nl.needs_rebuild(self.state, self.walls):
            return False
        self._remove_outside()
        self.nl.build(self.state, self.walls)
        check_time_step(self.dt, critical_time_step(self.state, self.materials, self.nl,
                                                    self.walls))
        return True

    def compute_forces(self) -> None:
        """Add sphere–sphere and sphere–wall forces of the current positions."""
        add_sphere_forces(self.state, self.materials, self.nl, self.dt, self.parallel,
                          self.trapezoidal)
        if self.walls is not None:
            add_wall_forces(self.state, self.materials, self.nl, self.walls, self.dt,
                            self.trapezoidal)

    def advance(self) -> None:
        """Integrate one step (consumes the force buffers) and move the walls."""
        integrate(self.state, self.materials, self.dt, self.gravity, self.parallel)
        if self.walls is not None and self.walls.n:
            self.walls.point += self.walls.velocity * self.dt
        self.n_steps += 1
        self.time += self.dt

    def step(self, n: int = 1) -> None:
        """``n`` full steps in the fused loop (leaves Python only to rebuild neighbours)."""
        s, m, nl = self.state, self.materials, self.nl
        w = self.walls if self.walls is not None else self._no_walls
        g = self.gravity
        left = int(n)
        while left > 0:
            self.update_neighbours()
            wref = nl.wall_ref if nl.wall_ref.shape == w.point.shape else w.point.copy()
            done, status = run_steps(
                left, self.parallel, nl.skin, nl.pos_ref, wref,
                s.pos, s.vel, s.angvel, s.force, s.torque, s.radius, s.mass, s.inertia,
                s.material, s.active, m.young, m.stiffness_ratio, m.tan_friction,
                m.rolling_stiffness, m.rolling_plastic, m.damping,
                nl.pair_i, nl.pair_j, nl.chunk_pair_start, nl.n_chunks,
                nl.hist_s, nl.hist_r, nl.with_rolling, self.trapezoidal, nl.chunk_sphere_start,
                nl.chunk_wall_start,
                w.point, w.normal, w.velocity, w.material, nl.wall_sphere, nl.wall_id,
                nl.n_wc, nl.wall_hist_s, nl.wall_hist_r, nl.wall_fc, w.out_force,
                float(g[0]), float(g[1]), float(g[2]), self.dt, N_BLOCKS, self._block_f,
                nl.chunk_disp, nl.chunk_bad)
            left -= done
            self.n_steps += done
            self.time += done * self.dt
            if status == LOOP_NONFINITE:
                raise StabilityError(
                    f"non-finite sphere position at step {self.n_steps} (dt = {self.dt:.3e} s)")
            if status == LOOP_REBUILD and done == 0 and not self.nl.needs_rebuild(s, self.walls):
                raise StabilityError("neighbour list cannot be brought up to date")

    # -------------------------------------------------------------- driver
    def run(self, max_steps: int, unbalanced_tol: float | None = None,
            ke_tol: float | None = None, check_every: int = 100,
            min_steps: int = 0) -> RunReport:
        """Step until both given ratios are below their tolerances, or ``max_steps``.

        The unbalanced-force ratio is measured from the force buffers of every
        ``check_every``-th step; the kinetic-energy ratio is KE over the largest KE seen.
        With no tolerance given the run does exactly ``max_steps`` steps.
        """
        t0 = time.perf_counter()
        builds0 = self.nl.n_builds
        removed0 = self.n_removed
        ke_max = 0.0
        unb = np.inf
        ke = kinetic_energy(self.state)
        ratio = 1.0
        converged = False
        k = 0
        while k < max_steps:
            n_fast = min(check_every - 1 - (k % check_every), max_steps - 1 - k)
            if n_fast > 0:
                self.step(n_fast)
                k += n_fast
            self.update_neighbours()
            self.compute_forces()
            unb = unbalanced_force(self.state, self.materials, self.nl, self.walls,
                                   self.gravity)
            ke = kinetic_energy(self.state)
            ke_max = max(ke_max, ke)
            ratio = ke / ke_max if ke_max > 0 else 0.0
            if (unbalanced_tol is not None or ke_tol is not None) and k + 1 >= min_steps:
                ok_u = unbalanced_tol is None or unb < unbalanced_tol
                ok_k = ke_tol is None or ratio < ke_tol
                converged = ok_u and ok_k
            self.advance()
            k += 1
            if converged:
                break
        wall = time.perf_counter() - t0
        rep = RunReport(steps=k, wall_time=wall, converged=converged, unbalanced=float(unb),
                        ke_ratio=float(ratio), kinetic_energy=float(ke),
                        n_removed=self.n_removed - removed0,
                        n_rebuilds=self.nl.n_builds - builds0,
                        particle_steps_per_s=self.state.n_active * k / max(wall, 1e-12))
        log.info("DE run: %s", rep)
        return rep
