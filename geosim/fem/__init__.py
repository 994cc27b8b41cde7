"""Finite elements of geosim: hex8 (one-point + hourglass, 2x2x2 B-bar, or incompatible modes
for elastic parts), Belytschko-Tsay shells, elastic and Mohr-Coulomb materials, adaptive
dynamic relaxation (Dang & Meguid 2011, sect. 2.2-2.5.1).

Typical use::

    model = build_model(mesh, [Material(E=30e6, nu=0.25)])
    state = new_state(model)
    bc = BoundaryConditions.empty(model).fix("xmin").pressure("zmax", 1e3)
    result = solve(model, state, bc, tol=1e-6)

The coupled FE-DE loop calls :func:`internal_forces` / :meth:`Relaxation.step` itself.
"""

from geosim import _numba_cache  # noqa: F401  (first: stamps the kernels' cache entries)
from geosim.fem.bc import BoundaryConditions
from geosim.fem.materials import ELASTIC, MOHR_COULOMB, Material, MaterialTable
from geosim.fem.model import (
    FEModel,
    FEState,
    build_model,
    geostatic_stress,
    hex_stress,
    internal_forces,
    new_state,
    physical_mass,
    reset_displacements,
    set_active,
    set_initial_stress,
    set_shell_reference,
    shell_resultants,
    stiffness_bounds,
)
from geosim.fem.relaxation import Relaxation, RelaxationResult, StepInfo, solve, solve_path

__all__ = [
    "BoundaryConditions", "ELASTIC", "MOHR_COULOMB", "Material", "MaterialTable", "FEModel",
    "FEState", "build_model", "geostatic_stress", "hex_stress", "internal_forces", "new_state",
    "physical_mass", "reset_displacements", "set_active", "set_initial_stress",
    "set_shell_reference",
    "shell_resultants", "stiffness_bounds",
    "Relaxation", "RelaxationResult", "StepInfo", "solve", "solve_path",
]
