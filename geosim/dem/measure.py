"""Measurements of a DE state: energies, unbalanced-force ratio, coordination number,
Love–Weber average stress and porosity of a region."""

from __future__ import annotations

import numpy as np

from geosim.dem import _measure_kernels as K
from geosim.dem.neighbours import NeighbourList
from geosim.dem.state import DEState, Materials
from geosim.dem.walls import Walls


def _wall_args(nl: NeighbourList, walls: Walls | None):
    if walls is None or walls.n == 0 or nl.n_wc == 0:
        z3 = np.zeros((1, 3))
        return (nl.wall_sphere[:0], nl.wall_id[:0], 0, z3, z3, np.zeros(1, np.int32),
                nl.wall_hist_s[:0])
    return (nl.wall_sphere, nl.wall_id, nl.n_wc, walls.point, walls.normal, walls.material,
            nl.wall_hist_s)


def kinetic_energy(state: DEState) -> float:
    """Translational plus rotational kinetic energy of the active spheres (J)."""
    return float(K.kinetic_energy(state.vel, state.angvel, state.mass, state.inertia,
                                  state.active))


def elastic_energy(state: DEState, materials: Materials, nl: NeighbourList,
                   walls: Walls | None = None) -> float:
    """Energy stored in the normal, shear and rolling springs (J)."""
    m = materials
    ws, wi, nwc, wp, wn, wm, whs = _wall_args(nl, walls)
    whr = nl.wall_hist_r if nwc else nl.wall_hist_r[:0]
    return float(K.elastic_energy(state.pos, state.radius, state.material, m.young,
                                  m.stiffness_ratio, m.tan_friction, m.rolling_stiffness,
                                  m.rolling_plastic, nl.pair_i, nl.pair_j, nl.hist_s,
                                  nl.hist_r, nl.with_rolling, ws, wi, nwc, wp, wn, wm, whs,
                                  whr))


def unbalanced_force(state: DEState, materials: Materials, nl: NeighbourList,
                     walls: Walls | None = None, gravity=(0.0, 0.0, -9.81),
                     use_max: bool = False) -> float:
    """Mean (or max) resultant force on a sphere over the mean contact force.

    ``mean_i |f_i + m_i g| / mean_c |f_c|`` as YADE's ``unbalancedForce``; must be called
    after the contact forces of a step were added and before :func:`integrate` consumes
    them. Returns ``inf`` when there is no contact.
    """
    g = np.asarray(gravity, float)
    s_f, m_f, n_b = K.resultant_force_sum(state.force, state.mass, state.active,
                                          g[0], g[1], g[2])
    m = materials
    ws, wi, nwc, wp, wn, wm, whs = _wall_args(nl, walls)
    s_c, n_c = K.contact_force_sum(state.pos, state.radius, state.material, m.young,
                                   m.stiffness_ratio, m.tan_friction, m.rolling_stiffness,
                                   m.rolling_plastic, nl.pair_i, nl.pair_j, nl.hist_s,
                                   ws, wi, nwc, wp, wn, wm, whs)
    if n_c == 0 or n_b == 0 or s_c == 0:
        return np.inf
    num = m_f if use_max else s_f / n_b
    return float(num / (s_c / n_c))


def sphere_contact_force(state: DEState, materials: Materials, nl: NeighbourList) -> np.ndarray:
    """Sum of the magnitudes of the sphere–sphere contact forces on each sphere, (n,) N.

    What force-chain pictures colour the spheres by; facet and wall contacts are not
    included. Inactive spheres get 0.
    """
    m = materials
    out = np.zeros(state.n)
    K.sphere_contact_force(state.pos, state.radius, state.material, state.active, m.young,
                           m.stiffness_ratio, m.tan_friction, m.rolling_stiffness,
                           m.rolling_plastic, nl.pair_i, nl.pair_j, nl.hist_s, out)
    return out


def contact_counts(state: DEState, nl: NeighbourList, walls: Walls | None = None,
                   with_walls: bool = True) -> np.ndarray:
    """Contacts in overlap per sphere, int64 (n,)."""
    ws, wi, nwc, wp, wn, _wm, _h = _wall_args(nl, walls)
    out = np.zeros(state.n, np.int64)
    K.contact_counts(state.pos, state.radius, state.active, nl.pair_i, nl.pair_j, ws, wi, nwc,
                     wp, wn, with_walls, out)
    return out


def coordination_number(state: DEState, nl: NeighbourList, walls: Walls | None = None,
                        with_walls: bool = False, skip_rattlers: bool = False,
                        region=None) -> float:
    """Mean contacts per active sphere ``Z = Σ_i c_i / n``.

    Parameters
    ----------
    with_walls : bool
        Count sphere–wall contacts too.
    skip_rattlers : bool
        Leave out spheres with fewer than two contacts (from both sums).
    region : (lo, hi), optional
        Only spheres whose centres lie in the box.
    """
    c = contact_counts(state, nl, walls, with_walls)
    sel = state.active.copy()
    if region is not None:
        lo, hi = (np.asarray(a, float) for a in region)
        sel &= np.all((state.pos >= lo) & (state.pos < hi), axis=1)
    if skip_rattlers:
        sel &= c >= 2
    return float(c[sel].sum() / max(1, np.count_nonzero(sel)))


def average_stress(state: DEState, materials: Materials, nl: NeighbourList, lo, hi) -> np.ndarray:
    """Love–Weber average stress of the box [lo, hi] (Pa, tension positive), (3, 3).

    ``σ = −(1/V) Σ_{c ∈ V} f_c ⊗ l_c`` over sphere contacts whose contact point lies in the
    box, ``l_c`` the branch vector from *i* to *j* and ``f_c`` the force on *j*.
    """
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    m = materials
    out = np.zeros((3, 3))
    K.love_weber(state.pos, state.radius, state.material, m.young, m.stiffness_ratio,
                 m.tan_friction, m.rolling_stiffness, m.rolling_plastic, nl.pair_i, nl.pair_j,
                 nl.hist_s, lo, hi, out)
    vol = float(np.prod(hi - lo))
    return -out / vol


def porosity(state: DEState, lo, hi, n_sub: int = 24) -> float:
    """Porosity ``1 − V_solid/V`` of the box [lo, hi]; cut spheres by midpoint quadrature."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    vs = K.solid_volume_in_box(state.pos, state.radius, state.active, lo, hi, int(n_sub))
    return float(1.0 - vs / np.prod(hi - lo))
