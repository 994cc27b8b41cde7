"""Adaptive dynamic relaxation (paper sect. 2.2-2.5.1) for the FE domain.

The static problem K x = P is solved as the damped dynamic one
M x'' + c M x' + F(x) = P (eq. 15) with lumped M, central differences (eqs. 16-18, 25-26),
the Gerschgorin time-step bound (eqs. 19-20) and the mass-proportional damping coefficient
c = 2 sqrt(lambda_0) from the Rayleigh quotient of the current velocity (eqs. 22-24) -- no
damping parameter to guess.

Mass: ``"fictitious"`` (default for statics) scales each DOF's mass to its Gerschgorin row
sum, m_i = (alpha/4) sum_j |K_ij| dt^2 with dt = 1 and alpha = 1.1 (Underwood 1983): every
DOF then has the same bound lambda_max <= 4/alpha, so dt = 1 is stable and the iteration is
Jacobi-preconditioned. ``"physical"`` uses the density-lumped mass and
dt = safety * 2/sqrt(max_i sum_j |K_ij| / M_ii) (eq. 20); the coupled FE-DE loop uses this
one, with the DE bound (eq. 21) in the minimum.

The pieces are separate so the coupled loop can own the time loop:
:class:`Relaxation` (masses, dt, damping state) and :meth:`Relaxation.step`, which takes
extra external forces (e.g. sphere-facet contact forces) each step.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from geosim.errors import ConfigError, SolverError, StabilityError
from geosim.fem._dr_kernels import FREE, INACTIVE, PRESCRIBED, central_difference, rayleigh_terms
from geosim.fem.bc import BoundaryConditions
from geosim.fem.model import FEModel, FEState, internal_forces, physical_mass, stiffness_bounds

ALPHA_FICTITIOUS = 1.1


@dataclass
class StepInfo:
    """Measures of one step: force_ratio = ||P - F||_free / max(||P||_free, ||R||_fixed)."""

    force_ratio: float
    kinetic_energy: float
    damping: float


@dataclass
class RelaxationResult:
    """Outcome of :func:`solve`: a stage that did not converge says so."""

    converged: bool
    steps: int
    wall_time: float
    force_ratio: float
    ke_ratio: float
    damping: float
    dt: float
    message: str

    def __str__(self) -> str:
        return self.message


class Relaxation:
    """Masses, time step and adaptive damping of the FE relaxation; one step at a time.

    Parameters
    ----------
    model, state : FEModel, FEState
    mass : {"fictitious", "physical"}
    dt : float or None, s
        Override of the time step; refused above the Gerschgorin bound.
    damping : "adaptive" or float
        Adaptive Rayleigh-quotient damping (eqs. 22-24) or a fixed coefficient c (1/s).
    safety : float
        Fraction of the critical step used with physical mass (default 0.9).

    Raises
    ------
    SolverError
        ``dt`` above the stable bound, or physical mass with zero density.
    """

    def __init__(self, model: FEModel, state: FEState, mass: str = "fictitious",
                 dt: float | None = None, damping: str | float = "adaptive",
                 safety: float = 0.9) -> None:
        if mass not in ("fictitious", "physical"):
            raise ConfigError("must be 'fictitious' or 'physical'", "mass", mass)
        if not (damping == "adaptive" or (isinstance(damping, (int, float)) and damping >= 0)):
            raise ConfigError("must be 'adaptive' or a coefficient >= 0", "damping", damping)
        self.model, self.state = model, state
        self.mass_kind = mass
        self.damping_mode = damping
        rt, rr = stiffness_bounds(model)
        self.rows_t, self.rows_r = rt, rr
        if mass == "fictitious":
            self.dt_crit = math.sqrt(ALPHA_FICTITIOUS)
            self.m_t = ALPHA_FICTITIOUS / 4.0 * rt
            self.m_r = ALPHA_FICTITIOUS / 4.0 * rr
            default_dt = 1.0
        else:
            mt, mr = physical_mass(model)
            if np.any((rt > 0) & (mt <= 0)) or np.any((rr > 0) & (mr <= 0)):
                raise SolverError("physical mass needs a density > 0 for every active element")
            lam = 0.0
            with np.errstate(divide="ignore", invalid="ignore"):
                for r, m in ((rt, mt), (rr, mr)):
                    if r.size:
                        q = np.where(m > 0, r / np.where(m > 0, m, 1.0), 0.0)
                        lam = max(lam, float(q.max()))
            if lam <= 0:
                raise SolverError("no active element: nothing to relax")
            self.dt_crit = 2.0 / math.sqrt(lam)  # eqs. 19-20
            self.m_t, self.m_r = mt, mr
            default_dt = safety * self.dt_crit
        if dt is None:
            self.dt = default_dt
        else:
            if not dt > 0:
                raise ConfigError("time step must be > 0", "dt", dt)
            if dt > self.dt_crit:
                raise SolverError(
                    f"time step {dt:.4g} s exceeds the stable bound {self.dt_crit:.4g} s "
                    f"(Gerschgorin, paper eq. 20)")
            self.dt = float(dt)
        self.c = 0.0 if damping == "adaptive" else float(damping)
        n, r = model.n_nodes, model.n_rot
        self.f = np.zeros((n, 3))
        self.f_prev = np.zeros((n, 3))
        self.m = np.zeros((r, 3))
        self.m_prev = np.zeros((r, 3))
        self.p = np.zeros((n, 3))
        self.pm = np.zeros((r, 3))
        # moments enter the convergence norm divided by a shell length scale
        s = model.shell
        self.length = float(np.sqrt(s.area.mean())) if s.n else 1.0
        self.steps = 0
        self.ke_peak = 0.0
        self.ref_force = 0.0  # norm of the applied/reaction force of the last step, N
        # largest Gerschgorin row: an energy scale ref_force^2 / k_max for "at rest"
        kr = float(rr.max()) / self.length**2 if rr.size else 0.0
        self.k_max = max(float(rt.max()) if rt.size else 0.0, kr, 1e-300)
        self._status_t = np.zeros((n, 3), np.uint8)
        self._status_r = np.zeros((r, 3), np.uint8)
        self._bc_id = None

    def _status(self, bc: BoundaryConditions) -> None:
        st = np.where(self.m_t > 0, FREE, INACTIVE).astype(np.uint8)
        st[bc.fixed] = PRESCRIBED
        sr = np.where(self.m_r > 0, FREE, INACTIVE).astype(np.uint8)
        sr[bc.rot_fixed] = PRESCRIBED
        self._status_t, self._status_r = st, sr
        self._bc_id = (id(bc), bc.fixed.sum(), bc.rot_fixed.sum())

    def step(self, bc: BoundaryConditions, f_add: np.ndarray | None = None,
             m_add: np.ndarray | None = None) -> StepInfo:
        """One relaxation step x^n -> x^{n+1} (eqs. 23-26).

        Parameters
        ----------
        bc : BoundaryConditions
        f_add : (n_nodes, 3) float64, N, optional
            Extra external forces for this step (contact forces from the interface).
        m_add : (n_rot, 3) float64, N m, optional
        """
        if self._bc_id != (id(bc), bc.fixed.sum(), bc.rot_fixed.sum()):
            self._status(bc)
        st = self.state
        self.f, self.f_prev = self.f_prev, self.f
        self.m, self.m_prev = self.m_prev, self.m
        internal_forces(self.model, st, self.f, self.m)
        p, pm = bc.f_ext, bc.m_ext
        if f_add is not None:
            np.add(bc.f_ext, f_add, out=self.p)
            p = self.p
        if m_add is not None:
            np.add(bc.m_ext, m_add, out=self.pm)
            pm = self.pm
        dt = self.dt
        if self.damping_mode == "adaptive" and self.steps > 0:
            n1, d1 = rayleigh_terms(st.v, self.f, self.f_prev, self.m_t, self._status_t)
            n2, d2 = rayleigh_terms(st.omega, self.m, self.m_prev, self.m_r, self._status_r)
            num, den = n1 + n2, d1 + d2
            if den > 0 and num > 0:
                lam0 = num / (dt * den)  # eqs. 23-24
                self.c = min(2.0 * math.sqrt(lam0), 1.0 / dt)  # eq. 22
        r2, p2, q2, ke = central_difference(st.u, st.v, self.f, p, self.m_t, self._status_t,
                                            bc.u_presc, dt, self.c)
        rr2, rp2, rq2, rke = central_difference(st.rot, st.omega, self.m, pm, self.m_r,
                                                self._status_r, bc.rot_presc, dt, self.c)
        L2 = self.length**2
        ref = math.sqrt(max(p2 + rp2 / L2, q2 + rq2 / L2))
        res = math.sqrt(r2 + rr2 / L2)
        ke += rke
        self.steps += 1
        if not (math.isfinite(res) and math.isfinite(ke)):
            raise StabilityError(f"FE relaxation became non-finite at step {self.steps} "
                                 f"(dt = {dt:.4g}, c = {self.c:.4g})")
        self.ke_peak = max(self.ke_peak, ke)
        self.ref_force = ref
        ratio = res / ref if ref > 0 else (0.0 if res == 0 else math.inf)
        return StepInfo(ratio, ke, self.c)

    def reactions(self, bc: BoundaryConditions) -> np.ndarray:
        """Reaction forces F - P at prescribed DOFs from the last step, (n_nodes, 3) N."""
        r = self.f - bc.f_ext
        return np.where(bc.fixed, r, 0.0)


def solve(model: FEModel, state: FEState, bc: BoundaryConditions, tol: float = 1e-5,
          tol_ke: float = 1e-6, max_steps: int = 200_000, relax: Relaxation | None = None,
          min_steps: int = 10, ramp: int = 0, **kwargs) -> RelaxationResult:
    """Relax to static equilibrium: loop :meth:`Relaxation.step` until converged.

    Converged when the out-of-balance force ratio ||P - F||/max(||P||, ||R||) < ``tol``
    and the kinetic energy over its peak in this solve < ``tol_ke`` (a peak below
    1e-20 of the energy scale ||P||^2 / max_i sum_j |K_ij| counts as at rest). Never raises on
    non-convergence: ``result.converged`` is False and the message says so.

    Parameters
    ----------
    relax : Relaxation, optional
        Reuse masses and damping state (e.g. between load increments); else built from
        ``kwargs`` (``mass``, ``dt``, ``damping``).
    ramp : int
        Move prescribed displacements from their current values to their targets
        linearly over this many steps (0: in one step). Path-dependent (plastic) problems
        need it: a sudden jump is a dynamic load whose transient can yield the material
        along a path the quasi-static problem never takes.
    """
    rel = relax if relax is not None else Relaxation(model, state, **kwargs)
    rel.ke_peak = 0.0
    bc_run = bc
    if ramp > 0 and bc.fixed.any():
        start = np.where(bc.fixed, state.u, 0.0)
        rstart = np.where(bc.rot_fixed, state.rot, 0.0)
        bc_run = BoundaryConditions(model, bc.fixed, start.copy(), bc.f_ext, bc.rot_fixed,
                                    rstart.copy(), bc.m_ext)
    t0 = time.perf_counter()
    info = StepInfo(math.inf, math.inf, rel.c)
    k = 0
    ke_ratio = math.inf
    for k in range(1, max_steps + 1):
        if bc_run is not bc:
            if k <= ramp:
                w = k / ramp
                np.add(start, w * (bc.u_presc - start), out=bc_run.u_presc)
                np.add(rstart, w * (bc.rot_presc - rstart), out=bc_run.rot_presc)
            elif k == ramp + 1:
                bc_run.u_presc[:] = bc.u_presc
                bc_run.rot_presc[:] = bc.rot_presc
        info = rel.step(bc_run)
        # a model that starts in equilibrium only ever has round-off kinetic energy:
        # its ratio to a round-off peak means nothing, so compare with an energy scale
        e_scale = rel.ref_force**2 / rel.k_max
        ke_ratio = (info.kinetic_energy / rel.ke_peak
                    if rel.ke_peak > 1e-20 * e_scale else 0.0)
        if k >= max(min_steps, ramp + 1) and info.force_ratio < tol and ke_ratio < tol_ke:
            break
    wall = time.perf_counter() - t0
    ok = info.force_ratio < tol and ke_ratio < tol_ke
    msg = (f"{'converged' if ok else 'NOT converged'} after {k} steps in {wall:.3g} s: "
           f"force ratio {info.force_ratio:.3g} (tol {tol:g}), kinetic-energy ratio "
           f"{ke_ratio:.3g} (tol {tol_ke:g})")
    return RelaxationResult(ok, k, wall, info.force_ratio, ke_ratio, info.damping, rel.dt, msg)


def solve_path(model: FEModel, state: FEState, bc: BoundaryConditions, factors,
               callback=None, **kwargs) -> list[RelaxationResult]:
    """Follow a load/displacement path: scale the prescribed values and loads of ``bc``.

    For each factor lambda_k the prescribed displacements and external forces are
    lambda_k times those of ``bc`` and the model is relaxed to equilibrium (one
    :class:`Relaxation` reused across increments). ``callback(k, result, relax, bc_k)`` is
    called after each increment.
    """
    solve_kw = {k: kwargs.pop(k) for k in ("tol", "tol_ke", "max_steps", "min_steps", "ramp")
                if k in kwargs}
    rel = Relaxation(model, state, **kwargs)
    bck = BoundaryConditions(model, bc.fixed, bc.u_presc.copy(), bc.f_ext.copy(),
                             bc.rot_fixed, bc.rot_presc.copy(), bc.m_ext.copy())
    out = []
    for k, lam in enumerate(factors):
        np.multiply(bc.u_presc, lam, out=bck.u_presc)
        np.multiply(bc.f_ext, lam, out=bck.f_ext)
        np.multiply(bc.rot_presc, lam, out=bck.rot_presc)
        np.multiply(bc.m_ext, lam, out=bck.m_ext)
        res = solve(model, state, bck, relax=rel, **solve_kw)
        out.append(res)
        if callback is not None:
            callback(k, res, rel, bck)
    return out
