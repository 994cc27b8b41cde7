"""Central-difference integration with Cundall damping (eqs. 16–18, 27–28) and the DE
stable time step (eqs. 19, 21)."""

from __future__ import annotations

import numpy as np

from geosim.dem import _integrate_kernels as K
from geosim.dem.neighbours import N_BLOCKS, NeighbourList
from geosim.dem.state import DEState, Materials
from geosim.dem.walls import Walls
from geosim.errors import ConfigError, SolverError, StabilityError

_block = np.zeros(N_BLOCKS, dtype=np.int64)


def integrate(state: DEState, materials: Materials, dt: float, gravity=(0.0, 0.0, -9.81),
              parallel: bool = False) -> None:
    """Advance velocities and positions of the active spheres by one step.

    ``a = f/m + g`` damped per component by ``c = materials.damping[material]``:
    ``a ← a·(1 − c·sgn(a·(v + a·dt/2)))`` (eqs. 27–28); then ``v ← v + a·dt`` and
    ``x ← x + v·dt`` (eqs. 16–18); the same for spins with ``M/I``. The force and torque
    buffers are consumed and reset to zero.

    Raises
    ------
    StabilityError
        If a position became non-finite.
    """
    g = np.asarray(gravity, dtype=float)
    kernel = K.leapfrog_parallel if parallel else K.leapfrog_serial
    st = kernel(state.pos, state.vel, state.angvel, state.force, state.torque, state.mass,
                    state.inertia, state.material, state.active, materials.damping,
                    float(g[0]), float(g[1]), float(g[2]), float(dt), N_BLOCKS, _block)
    if st != K.STATUS_OK:
        raise StabilityError(
            f"non-finite sphere position after a step of dt = {dt:.3e} s; the step is "
            "probably above the stable limit or the input has overlaps far beyond the "
            "contact law's range")


def critical_time_step(state: DEState, materials: Materials, nl: NeighbourList | None = None,
                       walls: Walls | None = None, coordination: float = 12.0) -> float:
    """Stable central-difference step ``Δt_crit = 2/√λ_max`` (eqs. 19, 21).

    With a neighbour list, ``λ_max`` is bounded by block Gerschgorin row sums over every
    candidate contact, translation and rotation together (see
    ``_integrate_kernels.gerschgorin_rates``); two equal spheres on a normal spring give
    the exact ``2·√(m*/K_n)`` and a sphere on a wall ``2·√(m/K_n)``. Without one, each
    sphere is assumed to touch ``coordination`` copies of itself.

    Returns
    -------
    float, s
    """
    m = materials
    act = state.active
    if not np.any(act):
        return np.inf
    if nl is None:
        kn = 0.5 * 2.0 * m.young[state.material] * state.radius  # like sphere in series
        ks = m.stiffness_ratio[state.material] * kn
        kr = m.rolling_stiffness[state.material] * ks * state.radius**2
        rho = np.maximum(kn / state.mass, ks * (1 / state.mass + state.radius**2 / state.inertia))
        lam = np.max((coordination * 2.0 * (rho + kr / state.inertia))[act])
    else:
        rate = np.zeros(state.n)
        ws = nl.wall_sphere if walls is not None else nl.wall_sphere[:0]
        wm = walls.material if walls is not None else np.zeros(1, np.int32)
        K.gerschgorin_rates(state.radius, state.mass, state.inertia, state.material, act,
                            m.young, m.stiffness_ratio, m.tan_friction, m.rolling_stiffness,
                            m.rolling_plastic, nl.pair_i, nl.pair_j, nl.chunk_pair_start,
                            nl.n_chunks, ws, nl.wall_id, ws.shape[0], wm, rate)
        lam = float(np.max(rate))
    return np.inf if lam <= 0 else 2.0 / np.sqrt(lam)


def check_time_step(dt: float, dt_crit: float) -> None:
    """Refuse a step above the stable bound.

    Raises
    ------
    ConfigError
        ``dt`` not a positive number.
    SolverError
        ``dt > dt_crit``, naming both values.
    """
    if not (dt > 0 and np.isfinite(dt)):
        raise ConfigError("must be > 0", "dem.dt", dt)
    if dt > dt_crit:
        raise SolverError(
            f"dem.dt = {dt:.4e} s is above the stable DE time step {dt_crit:.4e} s "
            "(eq. 21, Gerschgorin bound over current contacts); use a smaller step")
