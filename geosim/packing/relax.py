"""Brief relaxation of a flipped packing, and the measurements that judge it.

The flipped packing is already an equilibrium wherever two mirror images meet (to the
sample's unbalanced-force ratio). :func:`relax` runs a few hundred steps without gravity on
the tiling of *whole* blocks, inside frictionless rigid walls on the block faces (which are
mirror planes, so the walls are exactly the sample's), so the seams settle under the
sample's stress; then it zeroes the velocities. Trimming comes after: a packing relaxed
after trimming would unload elastically towards its cut faces and lose contacts.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from geosim.dem import (
    DESolver,
    NeighbourList,
    box_walls,
    coordination_number,
    make_materials,
    make_state,
    porosity,
)
from geosim.packing.flip import Packing
from geosim.packing.sample import WALL_STIFFNESS_FACTOR

log = logging.getLogger(__name__)

#: From this many spheres the relaxation reorders them in space (every tenth neighbour
#: rebuild, the first included) and gives them back in their order: a tiling of many
#: blocks is laid out block after block, and at 256,000 spheres the unsorted force pass
#: ran 1.04-1.3x slower. Smaller tilings keep their order, and so their exact sums.
SORT_FROM = 20_000


@dataclass(frozen=True)
class RelaxReport:
    """Steps, wall time (s), final unbalanced-force ratio, and the largest overlap over
    the smaller radius before and after."""

    steps: int
    wall_time: float
    unbalanced: float
    max_overlap_before: float
    max_overlap_after: float


def max_overlap(position: np.ndarray, radius: np.ndarray, skin: float | None = None) -> float:
    """Largest sphere–sphere overlap over the smaller radius, ``max (r_i + r_j − d)/min(r)``."""
    pk = Packing(position, radius, 0)
    state, nl = contact_network(pk, skin)
    return _list_overlap(state, nl)


def _list_overlap(state, nl) -> float:
    """The largest overlap over the smaller radius among the pairs of a valid list ``nl``
    (every touching pair is in it)."""
    i, j = nl.pair_i[: nl.n_pairs], nl.pair_j[: nl.n_pairs]
    d = np.linalg.norm(state.pos[j] - state.pos[i], axis=1)
    rel = (state.radius[i] + state.radius[j] - d) / np.minimum(state.radius[i],
                                                               state.radius[j])
    return float(max(rel.max(initial=0.0), 0.0))


def contact_network(packing: Packing, skin: float | None = None):
    """A DE state (unit materials) and a built neighbour list of ``packing``."""
    mats = make_materials(1.0, 1.0, 0.0, 1.0)
    state = make_state(packing.position, packing.radius, mats)
    nl = NeighbourList(skin if skin is not None else 0.05 * float(np.median(packing.radius)),
                       sort_every=0)
    nl.build(state)
    return state, nl


def coordination(packing: Packing, region=None) -> float:
    """Mean contacts per sphere (centres in ``region`` = (lo, hi) if given)."""
    state, nl = contact_network(packing)
    return coordination_number(state, nl, region=region)


def box_porosity(packing: Packing, lo, hi) -> float:
    """Porosity of the box [lo, hi] (spheres cut by the box counted by quadrature)."""
    mats = make_materials(1.0, 1.0, 0.0, 1.0)
    return porosity(make_state(packing.position, packing.radius, mats), lo, hi)


def slab_profile(packing: Packing, axis: int, centres, width: float, lo, hi) -> np.ndarray:
    """Porosity of slabs ``[c − w/2, c + w/2]`` normal to ``axis`` within the box, (k,)."""
    mats = make_materials(1.0, 1.0, 0.0, 1.0)
    state = make_state(packing.position, packing.radius, mats)
    out = []
    for c in np.atleast_1d(centres):
        a = np.array(lo, float)
        b = np.array(hi, float)
        a[axis], b[axis] = c - 0.5 * width, c + 0.5 * width
        out.append(porosity(state, a, b))
    return np.array(out)


def relax(packing: Packing, kn: float, ks_kn: float, friction: float, density: float,
          max_steps: int = 400, unbalanced_tol: float = 0.01, damping: float = 0.7,
          box=None) -> tuple[Packing, RelaxReport]:
    """Relax ``packing`` briefly without gravity; returns the moved packing and a report.

    Parameters
    ----------
    packing : Packing
    kn, ks_kn, friction, density
        Micro-parameters (Pa, -, degrees, kg/m³).
    max_steps : int
        Step budget ("briefly").
    unbalanced_tol : float
        Stop earlier when the unbalanced-force ratio falls below it.
    damping : float
        Cundall damping of the relaxation.
    box : (lo, hi), optional
        Frictionless rigid walls on this box. Pass the box of whole 2L blocks
        (:func:`~geosim.packing.flip.block_box`): its faces are mirror planes, where a wall
        is exactly the sample's wall, so nothing unloads. Default: the bounding box of the
        sphere surfaces.
    """
    t0 = time.perf_counter()
    mats = make_materials([kn, WALL_STIFFNESS_FACTOR * kn], ks_kn, [friction, 0.0], density,
                          damping=damping)
    state = make_state(packing.position, packing.radius, mats, 0)
    if box is None:
        lo = (packing.position - packing.radius[:, None]).min(axis=0)
        hi = (packing.position + packing.radius[:, None]).max(axis=0)
    else:
        lo, hi = (np.asarray(a, float) for a in box)
    w = box_walls(lo, hi, material=1)
    solver = DESolver(state, mats, w, gravity=(0.0, 0.0, 0.0),
                      sort_every=10 if packing.n >= SORT_FROM else 0)
    # the overlaps from the solver's own lists (valid at the start and at the end): two
    # fewer neighbour searches of the whole tiling, 5 s each at 256,000 spheres
    before = _list_overlap(state, solver.nl)
    rep = solver.run(max_steps, unbalanced_tol=unbalanced_tol, check_every=50)
    solver.update_neighbours()
    after = _list_overlap(state, solver.nl)
    state.vel[:] = 0.0
    state.angvel[:] = 0.0
    order = np.argsort(state.ids)
    out = Packing(state.pos[order], state.radius[order], packing.subzone, dict(packing.attrs))
    report = RelaxReport(rep.steps, time.perf_counter() - t0, rep.unbalanced, before, after)
    log.info("relax: %s", report)
    return out, report
