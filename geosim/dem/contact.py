"""Contact forces of a step: sphere–sphere pairs and sphere–wall pairs, added into the
state's force and torque buffers (eqs. 4–13)."""

from __future__ import annotations

from geosim.dem import _contact_kernels as K
from geosim.dem.neighbours import NeighbourList
from geosim.dem.state import DEState, Materials
from geosim.dem.walls import Walls


def add_sphere_forces(state: DEState, materials: Materials, nl: NeighbourList,
                      dt: float, parallel: bool = False, trapezoidal: bool = False) -> None:
    """Add every sphere–sphere contact force/torque into ``state.force``/``state.torque``.

    Updates the pair history (shear force, rolling moment) of ``nl`` in place. The
    neighbour list must be current (:meth:`NeighbourList.update`). ``parallel`` picks the
    multi-threaded kernel; both give bitwise the same sums. ``trapezoidal`` takes the
    shear and rolling increments by the trapezoidal rule (``geosim.dem.law``).
    """
    if nl.n_pairs == 0:
        return
    m = materials
    kernel = K.sphere_forces_parallel if parallel else K.sphere_forces_serial
    kernel(state.pos, state.vel, state.angvel, state.radius, state.material,
           m.young, m.stiffness_ratio, m.tan_friction, m.rolling_stiffness,
           m.rolling_plastic, nl.pair_i, nl.pair_j, nl.chunk_pair_start, nl.n_chunks,
           nl.hist_s, nl.hist_r, nl.with_rolling, bool(trapezoidal), float(dt), state.force,
           state.torque)


def add_wall_forces(state: DEState, materials: Materials, nl: NeighbourList, walls: Walls,
                    dt: float, trapezoidal: bool = False) -> None:
    """Add sphere–wall forces; the resultant on each wall goes to ``walls.out_force``.
    ``trapezoidal`` as in :func:`add_sphere_forces`."""
    if walls is None or walls.n == 0:
        return
    m = materials
    K.wall_forces(state.pos, state.vel, state.angvel, state.radius, state.material,
                  m.young, m.stiffness_ratio, m.tan_friction, m.rolling_stiffness,
                  m.rolling_plastic, walls.point, walls.normal, walls.velocity,
                  walls.material, nl.wall_sphere, nl.wall_id, nl.n_wc, nl.wall_hist_s,
                  nl.wall_hist_r, nl.with_rolling, bool(trapezoidal), float(dt), state.force,
                  state.torque,
                  nl.wall_fc, walls.out_force)
