"""The staged tunnel (the paper's section 5) on the finite-element side.

Stages, each run to equilibrium by :class:`~geosim.solver.loop.CoupledLoop`:

``initial``  geostatic stresses σv = ρ g |z|, σh = K0 σv in every element (or a uniform
             field for the wished-in-place check), the lining inactive; the small
             displacements of this equilibrium are then reset to zero.
``excavate`` the tunnel core is switched off; ``relax`` lets the wall move under the
             released stresses until the volume loss reaches its target (then the wall
             is held there) or equilibrium comes first (the results say how far it got);
             ``contraction`` prescribes the uniform radial contraction of the target;
             ``stress_release`` keeps (1 − release) of the core's support on the wall;
             ``wished_in_place`` installs the lining as the core goes;
             ``lining_contraction`` installs it as the core goes and shrinks it by the
             volume loss (PLAXIS's contraction: the lining is stress-free at a ring
             smaller than the opening by the target area, and pulls the ground after it).
``line``     the Belytschko–Tsay lining is switched on, stress-free at the wall's
             current displacement.

Boundaries: rollers on the vertical sides (smooth rigid), the bottom fixed (rough rigid),
as the paper's section 5.1.
"""

from __future__ import annotations

import math
import pickle
from dataclasses import dataclass, field

import numpy as np

from geosim.errors import ConfigError
from geosim.scene.model import ExcavateStage, InitialStage, LineStage, TunnelScene
from geosim.solver.loop import CoupledLoop, FEPart, StageResult


@dataclass
class StageRecord:
    """What a stage did, for the results file."""

    name: str
    kind: str
    result: StageResult
    notes: dict = field(default_factory=dict)


@dataclass
class TunnelModel:
    scene: TunnelScene
    mesh: object
    fe: FEPart
    gravity: float
    wall_rings: list  # per axial ring of wall nodes: node ids sorted by angle
    core: np.ndarray
    records: list = field(default_factory=list)
    #: largest kinetic energy of the stages so far (J), the floor of the energy ratio
    ke_peak: float = 0.0
    de: object = None  # geosim.stages.coupled.DEPart when the scene has a DE zone


def _fe_material(mat):
    from geosim.fem.materials import Material

    if mat.model == "elastic":
        return Material(E=mat.young, nu=mat.poisson, rho=mat.density)
    return Material(E=mat.young, nu=mat.poisson, rho=mat.density, kind="mohr_coulomb",
                    c=mat.cohesion, phi=mat.friction, psi=mat.dilatancy,
                    **({"tension": mat.tension_cutoff} if mat.tension_cutoff is not None else {}))


def build_tunnel(scene: TunnelScene, mesh=None) -> TunnelModel:
    """The FE model of a tunnel scene: soil hexes (core included), lining shells off."""
    from geosim.fem.model import build_model, new_state, set_active
    from geosim.mesh.build import build_mesh

    mesh = build_mesh(scene) if mesh is None else mesh
    soil = _fe_material(scene.materials[scene.domain.material])
    lining = _fe_material(scene.materials[scene.tunnel.lining.material])
    integration = "one_point" if scene.solver.integration == "reduced" else "full"
    model = build_model(mesh, [soil, lining], hex_material=0, shell_material=1,
                        shell_thickness=scene.tunnel.lining.thickness, integration=integration)
    set_active(model, shell_active=np.zeros(len(mesh.quad4), bool))
    state = new_state(model)
    fe = FEPart(model, state, None)
    tm = TunnelModel(scene, mesh, fe, scene.solver.gravity, _wall_rings(mesh, scene),
                     mesh.cell_sets["tunnel_core"])
    return tm


def _wall_rings(mesh, scene: TunnelScene) -> list:
    nodes = mesh.node_sets["tunnel_wall"]
    y = np.round(mesh.nodes[nodes, 1], 9)
    zc = -scene.tunnel.axis_depth
    rings = []
    for yy in np.unique(y):
        ids = nodes[y == yy]
        ang = np.arctan2(mesh.nodes[ids, 0], mesh.nodes[ids, 2] - zc)
        rings.append(ids[np.argsort(ang)])
    return rings


def boundary_conditions(tm: TunnelModel, gravity: bool = True):
    """Rollers on the sides, fixed bottom, and the weight of the active elements.

    Without gravity (the wished-in-place check), the uniform vertical stress of the initial
    stage is held at the ground surface by a surcharge of the same value.
    """
    from geosim.fem.bc import BoundaryConditions

    bc = (BoundaryConditions.empty(tm.fe.model).fix("side_xmin", "x").fix("side_xmax", "x")
          .fix("side_ymin", "y").fix("side_ymax", "y").fix("bottom", "xyz"))
    if gravity and tm.gravity > 0:
        bc = bc.gravity((0.0, 0.0, -tm.gravity))
    surcharge = getattr(tm, "surcharge", 0.0)
    if surcharge:
        bc = bc.pressure("ground_surface", surcharge)
    if tm.scene.domain.plane_strain:
        # Plane strain: no bending along the axis. The shell rotations about x and z (about
        # the hoop tangent, and the drilling one) are held, the in-section rotation about y
        # is free; without this a one-element slice bends anticlastically, with the
        # plane-stress stiffness E t^3/12 instead of E t^3/(12 (1 - nu^2)).
        bc = bc.fix_rotation(tm.mesh.node_sets["tunnel_wall"], "xz")
    return bc


def ring_losses(tm: TunnelModel) -> tuple[np.ndarray, np.ndarray]:
    """Axial position (m) and 1 − A/A0 of every wall ring (A: the area the displaced ring
    encloses, A0 the original)."""
    x0 = tm.mesh.nodes
    u = tm.fe.state.u
    y, losses = [], []
    for ids in tm.wall_rings:
        a0 = _area(x0[ids, 0], x0[ids, 2])
        a = _area(x0[ids, 0] + u[ids, 0], x0[ids, 2] + u[ids, 2])
        y.append(float(x0[ids, 1].mean()))
        losses.append(1.0 - a / a0)
    return np.array(y), np.array(losses)


def loss_rings(tm: TunnelModel, y: np.ndarray) -> np.ndarray:
    """Which rings (mask over ``y``) the volume loss of the excavation is measured on.

    All of them without a DE zone. With one, the rings at least two tunnel diameters along
    the axis from the zone's span (else one diameter, else outside the span, else all): the
    FE sections, which behave as the FE-only run's (released by the same fraction they carry
    the same lining forces to 1 %, docs/validation.md), while the rings in and next to the
    zone move more, up to twice as much. The DE zone is a window on the same excavation,
    so it must not set how far the whole tunnel is released.
    """
    zone = tm.scene.de_zone if tm.de is not None else None
    if zone is None:
        return np.ones(len(y), bool)
    y0, y1 = zone.y
    gap = np.maximum(y0 - y, y - y1)  # > 0 outside the span
    d = tm.scene.tunnel.diameter
    for mask in (gap >= 2 * d, gap >= d, gap > 0):
        if mask.any():
            return mask
    return np.ones(len(y), bool)


def _loss_notes(tm: TunnelModel) -> dict:
    """With a DE zone: the volume loss over all rings and over those in the zone's span."""
    if tm.de is None:
        return {}
    y, losses = ring_losses(tm)
    y0, y1 = tm.scene.de_zone.y
    inside = (y >= y0) & (y <= y1)
    out = {"volume_loss_all_rings": float(losses.mean())}
    if inside.any():
        out["volume_loss_de_section"] = float(losses[inside].mean())
    return out


def volume_loss(tm: TunnelModel) -> float:
    """Mean of 1 − A/A0 over the wall rings of :func:`loss_rings`."""
    y, losses = ring_losses(tm)
    return float(np.mean(losses[loss_rings(tm, y)]))


def _area(x, z) -> float:
    return 0.5 * abs(float(np.dot(x, np.roll(z, -1)) - np.dot(z, np.roll(x, -1))))


#: With spheres, the finite elements take one step (of FE_EVERY sphere steps, masses
#: scaled to it) per FE_EVERY sphere steps: a granular zone needs several times more steps
#: to settle than the relaxation of the elements round it, and an element step costs
#: several sphere steps (docs/performance.md).
FE_EVERY = 4


def _loop(tm: TunnelModel) -> CoupledLoop:
    if tm.de is None:
        return CoupledLoop(fe=tm.fe, safety=tm.scene.solver.safety)
    return CoupledLoop(fe=tm.fe, de=tm.de.solver, interface=tm.de.interface, facet_material=1,
                       safety=tm.scene.solver.safety, dt=tm.scene.solver.time_step,
                       fe_mass="scaled", fe_every=FE_EVERY)


def _run(tm: TunnelModel, loop: CoupledLoop, stage, progress, stop=None,
         check_every: int = 50, min_steps: int = 20, loosen: float = 1.0) -> StageResult:
    """Run ``loop`` to the scene's equilibrium; ``loosen`` multiplies the FE force and
    energy tolerances (the DE one stays)."""
    s = tm.scene.solver
    loop.ke_floor = tm.ke_peak
    max_steps = stage.max_steps or s.max_steps
    if hasattr(progress, "tol"):  # show the tolerance this run is held to
        progress.tol = loosen * s.force_tolerance
    res = loop.run(loosen * s.force_tolerance, loosen * s.energy_tolerance, max_steps,
                   check_every=check_every, min_steps=min(min_steps, max_steps),
                   progress=progress, stop=stop,
                   de_force_tol=s.de_force_tolerance if tm.de is not None else None)
    tm.ke_peak = max(tm.ke_peak, loop.ke_peak_seen)
    return res


def stage_initial(tm: TunnelModel, stage: InitialStage, progress=None) -> StageRecord:
    from geosim.fem.model import geostatic_stress, set_initial_stress

    model, state = tm.fe.model, tm.fe.state
    if stage.uniform_stress is not None:
        sv = -stage.uniform_stress
        sigma = np.array([stage.k0 * sv, stage.k0 * sv, sv, 0.0, 0.0, 0.0])
        gravity = False
        tm.surcharge = stage.uniform_stress
    else:
        sigma = geostatic_stress(model, stage.k0, g=tm.gravity)
        gravity = True
    tm.gravity_on = gravity
    set_initial_stress(model, state, sigma)
    tm.fe.bc = boundary_conditions(tm, gravity)
    notes = {}
    if tm.de is None:
        res = _run(tm, _loop(tm), stage, progress)
    else:
        res, notes = _initial_with_spheres(tm, stage, progress)
    umax = reset_displacements(tm)
    return StageRecord(stage.name or "initial", "initial", res,
                       {"max_displacement_reset_m": umax, **notes})


def reset_displacements(tm: TunnelModel) -> float:
    """End of ``initial``: displacements, velocities and strains count from here.

    With spheres, the mesh's reference moves to where the ground has settled (a few mm; the
    elements keep their geometry, small strain), so that zeroing the displacements leaves
    every facet where the spheres rest on it. Returns the largest displacement reset (m).
    """
    state = tm.fe.state
    umax = float(np.abs(state.u).max())
    if tm.de is not None:
        tm.mesh.nodes += state.u
        if tm.fe.model.mesh is not tm.mesh:
            tm.fe.model.mesh.nodes += state.u
    state.u[:] = 0.0
    state.v[:] = 0.0
    state.hex_strain[:] = 0.0  # strains count from the geostatic state
    return umax


def _initial_with_spheres(tm: TunnelModel, stage, progress) -> tuple[StageResult, dict]:
    """Geostatic equilibrium with a DE zone, in two steps.

    1. The elements are held in their geostatic state by the tractions the missing DE-zone
       elements would give (the residual of the geostatic stresses on the zone's boundary
       nodes), and the spheres settle under gravity against the still facets alone: cheap
       steps, and the packing finds its contacts with the facets before the ground leans
       on it.
    2. That support is removed and FE and DE run together until the spheres carry the
       ground round them.
    """
    from geosim.fem.model import internal_forces

    model, state, bc = tm.fe.model, tm.fe.state, tm.fe.bc
    f = np.zeros((model.n_nodes, 3))
    m = np.zeros((model.n_rot, 3))
    internal_forces(model, state, f, m)
    nodes = np.unique(tm.mesh.face_sets["de_boundary"])
    support = np.zeros_like(f)
    support[nodes] = (f - bc.f_ext)[nodes]
    support[bc.fixed] = 0.0
    bc.f_ext += support
    loop = _loop(tm)
    loop.freeze_fe = True
    # Frictionless facets while the spheres settle: sliding down still walls would hang
    # the zone on them by friction (a silo: with the zone's 2-4 m between its end faces,
    # most of the weight), where the ground and the zone settle together in the field.
    tanf = tm.de.solver.materials.tan_friction
    keep = tanf[1]
    tanf[1] = 0.0
    try:
        settle = _run(tm, loop, stage, progress)
    finally:
        tanf[1] = keep
    bc.f_ext -= support
    loop.freeze_fe = False
    res = _run(tm, loop, stage, progress)
    res = _joined([settle, res])
    notes = {"de_settle_steps": settle.steps, "de_settle_converged": settle.converged,
             "de_particle_density_kg_m3": float(tm.de.solver.materials.density[0]),
             **de_stress_report(tm, stage.k0)}
    if "de_sigma_v_Pa" in notes:
        notes["message"] = (
            f"DE zone above the crown: sigma_v {notes['de_sigma_v_Pa'] / 1e3:.1f} kPa, "
            f"sigma_h {notes['de_sigma_h_Pa'] / 1e3:.1f} kPa (K = {notes['de_k']:.2f}); the "
            f"K0 field there: {notes['k0_sigma_v_Pa'] / 1e3:.1f} and "
            f"{notes['k0_sigma_h_Pa'] / 1e3:.1f} kPa (K0 = {stage.k0:g})"
            + (f"; on the crown sigma_v is {100 * notes['de_sigma_v_crown_over_overburden']:.0f} %"
               " of its overburden" if "de_sigma_v_crown_over_overburden" in notes else ""))
    return res, notes


def de_stress_report(tm: TunnelModel, k0: float) -> dict:
    """The DE zone's average stress against the K0 field it continues.

    Love-Weber average over the part of the zone above the tunnel crown, two mean radii in
    from its faces, against sigma_v = rho g |z|, sigma_h = K0 sigma_v at that box's
    mid-depth (compression positive here, Pa); and the vertical stress of the column of
    spheres standing on the crown (±3D/16 across, D/4 high) against its overburden.
    """
    from geosim.dem.measure import average_stress

    scene, de = tm.scene, tm.de.solver
    zone = scene.de_zone
    r = float(np.mean(de.state.radius[de.state.active]))
    crown = -scene.tunnel.axis_depth + scene.tunnel.diameter / 2
    lo = np.array([zone.x[0], zone.y[0], max(zone.z[0], crown)]) + 2 * r
    hi = np.array([zone.x[1], zone.y[1], zone.z[1]]) - 2 * r
    if np.any(hi <= lo):
        return {}
    sig = -average_stress(de.state, de.materials, de.nl, lo, hi)
    rho = scene.materials[scene.domain.material].density
    sv = rho * tm.gravity * -0.5 * (lo[2] + hi[2])
    # the column standing on the crown (a quarter of a diameter wide and high), where a zone
    # settled onto a still core gathers its weight (docs/validation.md, "Above the crown")
    d = scene.tunnel.diameter
    clo = np.array([-0.1875 * d, zone.y[0] + 2 * r, crown + 2 * r])
    chi = np.array([0.1875 * d, zone.y[1] - 2 * r, crown + 2 * r + 0.25 * d])
    column = {}
    if zone.z[0] <= crown and np.all(chi > clo) and zone.x[0] < clo[0] and chi[0] < zone.x[1]:
        cv = -average_stress(de.state, de.materials, de.nl, clo, chi)[2, 2]
        column = {"de_crown_column_box_m": [clo.tolist(), chi.tolist()],
                  "de_sigma_v_crown_over_overburden":
                      float(cv / (rho * tm.gravity * -0.5 * (clo[2] + chi[2])))}
    return {"de_stress_box_m": [lo.tolist(), hi.tolist()], **column,
            "de_sigma_v_Pa": float(sig[2, 2]), "de_sigma_h_Pa": float(0.5 * (sig[0, 0] + sig[1, 1])),
            "k0_sigma_v_Pa": float(sv), "k0_sigma_h_Pa": float(k0 * sv),
            "de_sigma_v_over_k0_field": float(sig[2, 2] / sv) if sv > 0 else float("nan"),
            "de_k": float(0.5 * (sig[0, 0] + sig[1, 1]) / sig[2, 2]) if sig[2, 2] else float("nan")}


def activate_lining(tm: TunnelModel, mask=None) -> None:
    """Switch the lining on, stress-free at the wall's current displacements and rotations,
    so that it carries only what the ground does after it is installed
    (:func:`geosim.fem.model.set_shell_reference`)."""
    from geosim.fem.model import set_active, set_shell_reference

    model, state = tm.fe.model, tm.fe.state
    mask = np.ones(len(tm.mesh.quad4), bool) if mask is None else mask
    set_active(model, shell_active=mask)
    set_shell_reference(model, state, mask)


#: Excavation methods that install the lining as the core goes (no ``line`` stage after).
LINING_METHODS = ("wished_in_place", "lining_contraction")


def contract_lining(tm: TunnelModel, ref0: np.ndarray, volume_loss: float,
                    part: float = 1.0) -> None:
    """Make the installed lining stress-free on a ring whose area is (1 − volume_loss)
    of the opening's: its reference displacements are moved radially inwards by
    ``δ = r (1 − √(1 − volume_loss))``, so that at the wall's present position it is
    stretched by the hoop strain δ/r and pulls the ground in until the ring and the
    ground balance (a uniform radial shift of a faceted ring strains it in the hoop
    direction only: no bending, no axial strain). The volume loss reached is then
    smaller than the contraction by what the ground's pressure keeps the ring from
    shrinking, which for a lining much stiffer than its ground is little. ``part`` (0–1]
    of the contraction is applied, on ``ref0``, the lining's reference at activation."""
    s = tm.fe.model.shell
    r = tm.scene.tunnel.diameter / 2
    delta = r * (1.0 - math.sqrt(1.0 - volume_loss))
    x = tm.mesh.nodes[s.conn]  # (n_shell, 4, 3)
    radial = np.stack([x[..., 0], np.zeros(x.shape[:2]), x[..., 2] + tm.scene.tunnel.axis_depth],
                      axis=-1)
    radial /= np.linalg.norm(radial, axis=-1, keepdims=True)
    tm.fe.state.shell_ref[:, :, :3] = ref0[:, :, :3] - part * delta * radial


#: ``lining_contraction`` shrinks the lining steadily over this many steps, then runs
#: to equilibrium: a quasi-static path for a yielding ground (docs/validation.md)
CONTRACTION_RAMP_STEPS = 5000


def _contract(tm: TunnelModel, loop: CoupledLoop, stage, progress, follow_wall) -> StageResult:
    """Shrink the installed lining by the stage's volume loss over
    :data:`CONTRACTION_RAMP_STEPS` steps, then run on to equilibrium (one result)."""
    ref0 = tm.fe.state.shell_ref.copy()
    n, every = CONTRACTION_RAMP_STEPS, 10

    def ramp(k, r, e):
        # the part for the next ``every`` steps: all of it from step n - every on
        contract_lining(tm, ref0, stage.volume_loss, min(1.0, (k + every) / n))
        return follow_wall(k, r, e)

    contract_lining(tm, ref0, stage.volume_loss, min(1.0, every / n))
    return _run(tm, loop, stage, progress, ramp, check_every=every, min_steps=n)


#: Support fractions released one after the other by ``relax`` (each to equilibrium)
#: until the volume loss reaches its target.
RELEASE_LEVELS = (0.5, 0.8, 0.9, 0.95, 1.0)
MAX_RELEASE_STEPS = 12
#: how far towards the log-secant's prediction of the target a release step goes
RELEASE_GUESS = 0.5
#: a volume loss this close to the target counts as reached
VOLUME_LOSS_REACHED = 0.97
#: an equilibrium beyond this multiple of the target is taken back and a smaller release
#: tried, inside the bracket (:func:`_bracketed`)
VOLUME_LOSS_OVERSHOOT = 1.03
#: brackets narrower than this (in support fraction) keep what they reach
MIN_RELEASE_INCREMENT = 1e-3
#: a release is first run to this multiple of the scene's FE force and energy tolerances
EXPLORE_LOOSEN = 10.0
#: a release run so loose whose volume loss passes this multiple of the target is taken back
#: at once, before its equilibrium: the ground, yielding, only loses more
EARLY_OVERSHOOT = 1.5
#: ... and one whose forces are within those tolerances and whose volume loss has moved by
#: less than STEADY_CHANGE of the target over the last STEADY_CHECKS checks is taken as at
#: its loose equilibrium: a zone of spheres keeps the finite elements' kinetic energy above
#: its tolerance long after the wall has stopped (paper-scale zone: the FE energy ratio at
#: 4e-4 against 1e-5 after 34,000 steps of one release, its force ratio at 1e-4)
STEADY_CHANGE = 0.01
STEADY_CHECKS = 40


class _LossWatch:
    """The check callback of a loose release run: the DE-wall followers moved, then a stop
    when the volume loss is past :data:`EARLY_OVERSHOOT` times the target (``reason``
    'overshoot') or has settled (:data:`STEADY_CHANGE`; 'steady')."""

    def __init__(self, tm: TunnelModel, target: float, follow, force_tol: float,
                 progress=None, beta: float = 0.0):
        self.tm, self.target, self.follow, self.force_tol = tm, target, follow, force_tol
        self.progress, self.beta = progress, beta
        self.reason = ""
        self.history: list[float] = []

    def __call__(self, k: int, ratio: float, e_ratio: float) -> bool:
        self.follow(k, ratio, e_ratio)
        v = volume_loss(self.tm)
        if hasattr(self.progress, "detail"):
            self.progress.detail = (f"support {100 * self.beta:.4g} % released, volume loss "
                                    f"{100 * v:.3f} % of {100 * self.target:g} %")
        if v > EARLY_OVERSHOOT * self.target:
            self.reason = "overshoot"
            return True
        self.history.append(v)
        h = self.history
        if (ratio < self.force_tol and len(h) > STEADY_CHECKS
                and abs(v - h[-1 - STEADY_CHECKS]) < STEADY_CHANGE * self.target):
            self.reason = "steady"
            return True
        return False


def _bracketed(lo: tuple[float, float], hi: tuple[float, float], target: float) -> float:
    """The support fraction between ``lo`` and ``hi`` (each (fraction, volume loss), one
    below the target, one above) where the volume loss, taken exponential in the fraction,
    meets the ``target`` (linear while ``lo`` has none), kept a tenth of the bracket from
    either end so that the bracket shrinks.

    This is one step of regula falsi on log(v / target); :func:`stage_excavate` adds the
    Illinois rule (the end kept twice running has its value's logarithm halved), which
    stops the creep from one side that the logarithm's growth as the ground yields causes.
    """
    (b_lo, v_lo), (b_hi, v_hi) = lo, hi
    if v_lo > 0:
        t = math.log(target / v_lo) / math.log(v_hi / v_lo)
    else:
        t = (target - v_lo) / (v_hi - v_lo)
    return b_lo + min(0.9, max(0.1, t)) * (b_hi - b_lo)


@dataclass
class ReleaseSearch:
    """Where a ``relax`` excavation's release search stands between two releases: all
    that :func:`_release_search` needs to go on, so a checkpoint can hold it mid-stage."""

    levels: list  # fractions still to try, in order
    path: list  # kept equilibria, (fraction, volume loss), from (0, start)
    rejected: list = field(default_factory=list)  # overshoots taken back
    above: tuple | None = None  # (fraction, volume loss) of the smallest overshoot
    lo_eff: float | None = None  # Illinois: the bracket's lower value
    side: int = 0  # which end of the bracket moved last
    full: bool = False  # whether the last run went to the scene's tolerances
    runs: list = field(default_factory=list)  # StageResult of every run so far
    out_of_steps: bool = False  # the last run ended at its step limit, not settled


def _release_search(tm: TunnelModel, loop: CoupledLoop, base: np.ndarray, support: np.ndarray,
                    stage, progress, stop, search: ReleaseSearch | None = None,
                    keep=None) -> tuple[CoupledLoop, ReleaseSearch]:
    """Release the wall's support by the fractions of :data:`RELEASE_LEVELS` (an
    extrapolated guess inserted below a level when the last two equilibria point short of
    it), each to equilibrium, until one has the target volume loss; an overshoot is taken
    back (the model restored) and the bracket searched (:func:`_bracketed`).

    ``search`` continues a search where a checkpoint left it; ``keep(loop, search)`` is
    called between releases (the model at its last kept equilibrium), to checkpoint.
    Returns the loop (a new one after a restore) and the search as it ended.
    """
    target = stage.volume_loss
    if search is None:
        search = ReleaseSearch(list(RELEASE_LEVELS), [(0.0, volume_loss(tm))])
    sr = search
    while len(sr.runs) < MAX_RELEASE_STEPS:
        if keep is not None and sr.runs:
            keep(loop, sr)
        (b0, v0), (b1, v1) = sr.path[-2] if len(sr.path) > 1 else (None, None), sr.path[-1]
        if sr.above is not None:
            beta = _bracketed((b1, sr.lo_eff), sr.above, target)
        elif sr.levels:
            beta = sr.levels.pop(0)
            if b0 is not None and 0 < v0 < v1 < target:
                # half way to where the volume loss, exponential in the fraction through the
                # last two equilibria, meets the target: it grows ever faster as the ground
                # yields, and a released support cannot be put back
                guess = b1 + RELEASE_GUESS * math.log(target / v1) * (b1 - b0) / math.log(v1 / v0)
                if b1 < guess < beta:
                    sr.levels.insert(0, beta)
                    beta = guess
        else:
            break
        # the equilibrium below the target, to come back to when this release overshoots
        # (plastic ground does not recover when support is put back, a copy does)
        saved = pickle.dumps((tm.fe, tm.de, tm.ke_peak, loop), protocol=pickle.HIGHEST_PROTOCOL)
        tm.fe.bc.f_ext[:] = base + (1.0 - beta) * support
        if hasattr(progress, "detail"):
            progress.detail = f"support {100 * beta:.4g} % released"
        # to a loose equilibrium first: enough to place the volume loss against the target
        # (the tail to the scene's tolerance is most of a run's steps); only a release
        # that lands near the target is taken on to it
        watch = _LossWatch(tm, target, stop, EXPLORE_LOOSEN * tm.scene.solver.force_tolerance,
                           progress, beta)
        sr.runs.append(_run(tm, loop, stage, progress, watch, loosen=EXPLORE_LOOSEN))
        settled = sr.runs[-1].converged or watch.reason == "steady"
        vl, sr.full = volume_loss(tm), False
        if settled and VOLUME_LOSS_REACHED * target <= vl <= VOLUME_LOSS_OVERSHOOT * target:
            if hasattr(progress, "detail"):
                progress.detail = (f"support {100 * beta:.4g} % released, volume loss "
                                   f"{100 * vl:.3f} %: to the scene's tolerances")
            sr.runs.append(_run(tm, loop, stage, progress, stop))
            vl, sr.full = volume_loss(tm), True
            settled = sr.runs[-1].converged
        if not settled and watch.reason != "overshoot":
            sr.path.append((beta, vl))
            sr.out_of_steps = True
            break
        narrow = sr.above is not None and sr.above[0] - b1 < MIN_RELEASE_INCREMENT
        if vl <= VOLUME_LOSS_OVERSHOOT * target or narrow:
            sr.path.append((beta, vl))
            if vl >= VOLUME_LOSS_REACHED * target or narrow:
                break
            sr.lo_eff = vl
            if sr.above is not None:
                if sr.side == -1:  # the upper end kept twice running
                    sr.above = (sr.above[0], target * math.sqrt(sr.above[1] / target))
                sr.side = -1
            continue
        sr.rejected.append((beta, vl))
        if sr.above is not None and sr.side == +1:  # the lower end kept twice running
            sr.lo_eff = (target * math.sqrt(sr.lo_eff / target) if sr.lo_eff > 0
                         else 0.5 * (sr.lo_eff + target))
        if sr.lo_eff is None:
            sr.lo_eff = v1
        sr.above, sr.side = (beta, vl), +1
        tm.fe, tm.de, tm.ke_peak, loop = pickle.loads(saved)
        sr.full = False
    return loop, sr


def stage_excavate(tm: TunnelModel, stage: ExcavateStage, progress=None, resume=None,
                   keep=None) -> StageRecord:
    """Remove the core; the wall moves by one of the scene's methods (module docstring).

    ``relax`` releases the support the core gave the wall in steps (:data:`RELEASE_LEVELS`),
    each to equilibrium (steps shortened to half the log-secant's prediction near the target),
    and stops at the first fraction whose equilibrium has the target volume loss (within
    -3 % .. +3 %). An equilibrium beyond that is taken back (the model restored from a copy
    taken before that release) and a smaller fraction tried inside the bracket
    (:func:`_bracketed`). A quasi-static path, the same on every section whatever its mesh, where holding
    the wall at the first moment the target is crossed would freeze a transient (the
    relaxation's pseudo-dynamics moves fine and coarse rings at different paces). The
    support left (1 - fraction) is what the lining takes when it is installed.

    ``keep(state)``, when given, receives between two releases a picklable ``state`` from
    which ``resume=state`` continues the stage (the model as it was then): the run's
    checkpoint holds it, so an interrupted excavation loses one release, not all of them.
    """
    from geosim.fem.model import internal_forces, set_active

    if resume is not None:
        r = resume
        followers = r["followers"]
        return _relax(tm, stage, progress, r["loop"], r["base"], r["support"], followers,
                      _follower_stop(tm, followers), r["notes"], r["search"], keep)

    model, state = tm.fe.model, tm.fe.state
    active = model.hex_active.copy()
    active[tm.core] = False
    set_active(model, hex_active=active)
    gravity = getattr(tm, "gravity_on", True)
    bc = boundary_conditions(tm, gravity)
    notes = {"method": stage.method, "volume_loss_target": stage.volume_loss}
    wall = np.unique(np.concatenate(tm.wall_rings))
    if stage.method in LINING_METHODS:
        activate_lining(tm)
    support = np.zeros((model.n_nodes, 3))
    if stage.method in ("stress_release", "relax"):
        f = np.zeros((model.n_nodes, 3))
        m = np.zeros((model.n_rot, 3))
        internal_forces(model, state, f, m)
        support[wall] = (f - bc.f_ext)[wall]  # what the core supplied to hold the wall
    base = bc.f_ext.copy()
    if stage.method == "stress_release":
        bc.f_ext += (1.0 - stage.release) * support
    if stage.method == "contraction":
        r = tm.scene.tunnel.diameter / 2
        delta = r * (1.0 - math.sqrt(1.0 - stage.volume_loss))
        x = tm.mesh.nodes[wall]
        radial = np.column_stack([x[:, 0], np.zeros(len(x)), x[:, 2] + tm.scene.tunnel.axis_depth])
        radial /= np.linalg.norm(radial, axis=1)[:, None]
        for k in (0, 2):
            bc.fixed[wall, k] = True
            bc.u_presc[wall, k] = -delta * radial[:, k]
    followers = (np.zeros(0, np.int64), np.zeros(0, np.int64))
    if tm.de is not None:
        from geosim.stages.coupled import de_wall_followers, follow, set_facets

        set_facets(tm, tm.de, keep_core=stage.method not in LINING_METHODS)
        followers = de_wall_followers(tm)
        follow(bc, state, *followers)
    tm.fe.bc = bc
    loop = _loop(tm)
    stop = _follower_stop(tm, followers)
    if stage.method == "lining_contraction":
        runs = [_contract(tm, loop, stage, progress, stop)]
        notes["volume_loss_reached"] = volume_loss(tm)
        notes.update(_loss_notes(tm))
        return StageRecord(stage.name or "excavate", "excavate", runs[0], notes)
    if stage.method != "relax" or stage.volume_loss <= 0:
        res = _run(tm, loop, stage, progress, stop)
        notes["volume_loss_reached"] = volume_loss(tm)
        notes.update(_loss_notes(tm))
        return StageRecord(stage.name or "excavate", "excavate", res, notes)

    return _relax(tm, stage, progress, loop, base, support, followers, stop, notes, None, keep)


def _follower_stop(tm: TunnelModel, followers):
    """The check callback that moves the DE section's wall with the FE rings it follows."""
    from geosim.stages.coupled import follow

    def stop(_k, _r, _e):
        if len(followers[0]):
            follow(tm.fe.bc, tm.fe.state, *followers)
        return False

    return stop


def _relax(tm: TunnelModel, stage, progress, loop, base, support, followers, stop, notes,
           search, keep) -> StageRecord:
    """The ``relax`` excavation's release search (:func:`_release_search`) and its record."""
    target = stage.volume_loss

    def keep_search(loop_now, sr):
        keep({"loop": loop_now, "base": base, "support": support, "followers": followers,
              "notes": notes, "search": sr})

    loop, sr = _release_search(tm, loop, base, support, stage, progress, stop, search,
                               keep_search if keep is not None else None)
    runs, path, rejected = sr.runs, sr.path, sr.rejected
    if not sr.out_of_steps and not sr.full:  # the last release kept was run loose only
        runs.append(_run(tm, loop, stage, progress, stop))
        path[-1] = (path[-1][0], volume_loss(tm))
    res = _joined(runs)
    beta, vl = path[-1]
    notes = dict(notes)
    notes.update(volume_loss_reached=vl, support_released=beta,
                 release_path=[[float(b), float(v)] for b, v in path[1:]], **_loss_notes(tm))
    if rejected:
        notes["release_overshoots"] = [[float(b), float(v)] for b, v in rejected]
    if vl < VOLUME_LOSS_REACHED * target and rejected and runs[-1].converged:
        b_hi, v_hi = rejected[-1]
        notes["message"] = (f"the release took {len(runs)} runs (at most {MAX_RELEASE_STEPS}) "
                            f"and stopped at a volume loss of {100 * vl:.3g} % with "
                            f"{100 * beta:.4g} % of the support released; releasing "
                            f"{100 * b_hi:.4g} % gave {100 * v_hi:.3g} % "
                            f"(target {100 * target:g} %)")
    elif vl < VOLUME_LOSS_REACHED * target:
        notes["message"] = (f"relaxation alone reached a volume loss of {100 * vl:.3g} % "
                            f"(target {100 * target:g} %) with all the core's support "
                            "released: use method = 'contraction' to impose the target")
    return StageRecord(stage.name or "excavate", "excavate", res, notes)


def _joined(runs: list[StageResult]) -> StageResult:
    """One result for consecutive runs of a stage: steps and times added, the last's state.

    The message is the last run's, with the totals in place of its own steps and time
    (``... after N steps in T s``), and the number of runs said when there are several.
    """
    import re

    last = runs[-1]
    steps = np.cumsum([0] + [r.steps for r in runs])
    wall = float(sum(r.wall_time for r in runs))
    total = f"after {int(steps[-1])} steps in {wall:.3g} s"
    if len(runs) > 1:
        total += f" ({len(runs)} runs)"
    message = re.sub(r"after \d+ steps in \S+ s", lambda _m: total, last.message, count=1)
    return StageResult(last.converged, int(steps[-1]), wall,
                       last.force_ratio, last.energy_ratio, last.dt, message,
                       np.concatenate([r.history_step + o for r, o in zip(runs, steps[:-1],
                                                                          strict=True)]),
                       np.concatenate([r.history_force for r in runs]))


def stage_line(tm: TunnelModel, stage: LineStage, progress=None) -> StageRecord:
    """Install the lining; a wall held at its volume-loss target is released onto it."""
    activate_lining(tm)
    if tm.de is not None:
        from geosim.stages.coupled import set_facets

        set_facets(tm, tm.de, keep_core=False)
    tm.fe.bc = boundary_conditions(tm, getattr(tm, "gravity_on", True))
    res = _run(tm, _loop(tm), stage, progress)
    return StageRecord(stage.name or "line", "line", res)


def stage_void(tm: TunnelModel, stage, radius: float, progress=None) -> StageRecord:
    """Remove the spheres within ``radius`` of the void centre and run to equilibrium."""
    from geosim.stages.coupled import remove_void

    n = remove_void(tm.de, stage.centre, radius)
    res = _run(tm, _loop(tm), stage, progress)
    return StageRecord(f"void_{radius:g}", "void", res,
                       {"void_radius_m": radius, "spheres_removed": n,
                        "void_ratio_RvpiD": radius / (np.pi * tm.scene.tunnel.diameter)})


STAGES = {"initial": stage_initial, "excavate": stage_excavate, "line": stage_line}


def stage_steps(scene: TunnelScene) -> list[tuple[object, float | None]]:
    """The stages as run: one entry per stage, one per radius of a void stage."""
    out = []
    for st in scene.stages:
        if st.kind == "void":
            out += [(st, r) for r in st.radii]
        else:
            out.append((st, None))
    return out


def run_one(tm: TunnelModel, stage, radius: float | None, progress=None, resume=None,
            keep=None) -> StageRecord:
    """Run one stage (one radius of a void stage). ``keep``/``resume``: the mid-stage
    checkpoint of an excavation (:func:`stage_excavate`); other stages run whole."""
    if stage.kind == "excavate":
        return stage_excavate(tm, stage, progress, resume=resume, keep=keep)
    if stage.kind == "void":
        if tm.de is None:
            raise ConfigError("needs a DE zone", "stages.kind", stage.kind)
        return stage_void(tm, stage, radius, progress)
    return STAGES[stage.kind](tm, stage, progress)


def run_stages(scene: TunnelScene, progress=None, on_stage=None, cache_dir=None,
               mesh=None) -> TunnelModel:
    """Run every stage of a tunnel scene (FE-DE when it has an enabled DE zone)."""
    tm = build_tunnel(scene, mesh)
    if scene.de_zone is not None and scene.de_zone.enabled:
        from geosim.stages.coupled import attach_de

        tm.de = attach_de(tm, cache_dir)
    for st, radius in stage_steps(scene):
        rec = run_one(tm, st, radius, progress)
        tm.records.append(rec)
        if on_stage is not None:
            on_stage(tm, rec)
    return tm


def run_fe_stages(scene: TunnelScene, progress=None, on_stage=None) -> TunnelModel:
    """Run the stages of a tunnel scene on the finite elements only (no DE zone)."""
    if scene.de_zone is not None and scene.de_zone.enabled:
        raise ConfigError("has an enabled DE zone: use run_stages", "de_zone.enabled", True)
    return run_stages(scene, progress, on_stage)
