"""FE–DE interface: triangle facets on FE surfaces and sphere–facet contact (paper §3).

Public API
----------
:func:`~geosim.interface.facets.build_facets`, :func:`~geosim.interface.facets.facets_from_mesh`
    Facets from FE quads (four triangles around a centre node, eq. 29) and triangles.
:class:`~geosim.interface.contact.Interface`, :func:`~geosim.interface.contact.interface_forces`
    Candidate lists with contact history, and the force call of one time step.
:func:`~geosim.interface.contact.interface_time_step`, :func:`~geosim.interface.contact.contact_rates`
    The sphere-side critical step with the interface stiffness (eqs. 19, 21), and the
    Gerschgorin row sums the acting contacts add to spheres and FE nodes (eq. 20).

Method and conventions: ``docs/interface.md``.
"""

from geosim import _numba_cache  # noqa: F401  (first: stamps the kernels' cache entries)
from geosim.interface.contact import (
    Interface,
    contact_rates,
    interface_forces,
    interface_stiffness,
    interface_time_step,
)
from geosim.interface.facets import Facets, build_facets, facets_from_mesh

__all__ = [
    "Facets",
    "Interface",
    "build_facets",
    "contact_rates",
    "facets_from_mesh",
    "interface_forces",
    "interface_stiffness",
    "interface_time_step",
]
