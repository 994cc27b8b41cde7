"""Discrete elements: spheres with linear contact, Mohr–Coulomb friction, rolling
resistance and Cundall damping (Dang & Meguid 2011, §2.1, §2.4, §2.5.2).

Public API
----------
state      : :class:`Materials`, :func:`make_materials`, :class:`DEState`, :func:`make_state`
walls      : :class:`Walls`, :func:`box_walls`
neighbours : :class:`NeighbourList` (``update``, ``build``, ``invalidate``)
contact    : :func:`add_sphere_forces`, :func:`add_wall_forces`
law        : :func:`linear_contact`, :func:`pair_parameters`, :func:`series` (njit scalars)
integrate  : :func:`integrate`, :func:`critical_time_step`, :func:`check_time_step`
measure    : :func:`kinetic_energy`, :func:`elastic_energy`, :func:`unbalanced_force`,
             :func:`coordination_number`, :func:`contact_counts`, :func:`average_stress`,
             :func:`porosity`
solver     : :class:`DESolver`, :class:`RunReport`
"""

from geosim import _numba_cache  # noqa: F401  (first: stamps the kernels' cache entries)
from geosim.dem.contact import add_sphere_forces, add_wall_forces
from geosim.dem.integrate import check_time_step, critical_time_step, integrate
from geosim.dem.law import linear_contact, pair_parameters, series
from geosim.dem.measure import (
    average_stress,
    contact_counts,
    coordination_number,
    elastic_energy,
    kinetic_energy,
    porosity,
    unbalanced_force,
)
from geosim.dem.neighbours import NeighbourList
from geosim.dem.solver import DESolver, RunReport
from geosim.dem.state import DEState, Materials, make_materials, make_state
from geosim.dem.walls import Walls, box_walls

__all__ = [
    "DESolver", "DEState", "Materials", "NeighbourList", "RunReport", "Walls",
    "add_sphere_forces", "add_wall_forces", "average_stress", "box_walls", "check_time_step",
    "contact_counts", "coordination_number", "critical_time_step", "elastic_energy",
    "integrate", "kinetic_energy", "linear_contact", "make_materials", "make_state",
    "pair_parameters", "porosity", "series", "unbalanced_force",
]
