"""The initial small sample of the flipping algorithm: a cube of spheres compacted to a
target porosity under an isotropic stress, reproducible from its seed.

Method (radius expansion with a friction-decrease loop, as in YADE's triaxial tutorial):

1. Radii are drawn uniform in ``r̄·[1 − s, 1 + s]`` and the cube edge is chosen so that the
   drawn spheres fill it at the target porosity ``n``: ``L³ = V_s/(1 − n)``.
2. The spheres start on a jittered lattice (no overlaps) with radii ``a·r_i``, ``a ≈ 0.7``,
   between six rigid, frictionless, very stiff walls.
3. A servo grows the radius scale ``a`` until the mean wall stress is the target ``σ0``:
   ``Δ ln a = clip(κ·(σ0 − p)/k_p, −g, g)`` per step, with the pressure stiffness
   ``k_p = dp/d ln a = (1/3V) Σ_c K_n,c l_c²`` estimated from the current contacts.
4. While the porosity ``1 − a³(1 − n)`` is above the target at ``p ≈ σ0``, the compaction
   friction is lowered step by step; the spheres slide into a denser state. When the
   target porosity is reached the particle friction is restored and the sample is relaxed
   to equilibrium at ``σ0``.
5. Finally every coordinate is divided by ``a``, so the radii are exactly the drawn ones;
   with ``k = 2·E·r`` a uniform scaling leaves every stress unchanged.

Walls are frictionless and ``1e3`` times stiffer than a sphere, so a sphere on a wall feels
``K_n ≈ 2·E·r``: exactly what it feels from its own mirror image across the wall (overlap
2δ, series stiffness ``E·r``). That makes the flipped copies an equilibrium of their own
(see :mod:`geosim.packing.flip`).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from geosim.dem import DESolver, Walls, box_walls, make_materials, make_state, unbalanced_force
from geosim.dem.measure import contact_counts
from geosim.errors import ConfigError, PackingError

log = logging.getLogger(__name__)

#: Densest packing of equal spheres (Kepler–Hales): porosity 1 − π/(3√2).
DENSEST_POROSITY = 1.0 - math.pi / (3.0 * math.sqrt(2.0))
#: Wall modulus as a multiple of the sphere modulus (a practically rigid wall).
WALL_STIFFNESS_FACTOR = 1.0e3


@dataclass(frozen=True)
class SampleSpec:
    """What the initial sample must be.

    Attributes
    ----------
    n_spheres : int
    radius_mean : float, m
    radius_spread : float, -
        Radii uniform in ``radius_mean·[1 − spread, 1 + spread]``, spread in [0, 1).
    porosity : float, -
        Target porosity of the cube.
    stress : float, Pa
        Isotropic confining stress σ0 of the compacted sample.
    kn, ks_kn, friction, rolling_stiffness, rolling_plastic, density, damping
        Micro-parameters (Table III): modulus (Pa), α, friction angle (degrees), β, η,
        density (kg/m³), Cundall damping.
    seed : int
    porosity_tol : float
        Accepted distance to the target porosity.
    """

    n_spheres: int
    radius_mean: float
    radius_spread: float
    porosity: float
    stress: float = 100e3
    kn: float = 0.75e9
    ks_kn: float = 0.02
    friction: float = 35.0
    rolling_stiffness: float = 0.0
    rolling_plastic: float = 0.0
    density: float = 3070.0
    damping: float = 0.2
    seed: int = 1
    porosity_tol: float = 0.004

    def __post_init__(self) -> None:
        check_spec(self)

    def as_attrs(self) -> dict:
        """The spec as a flat dict of numbers (netCDF attributes, cache key)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def check_spec(spec: SampleSpec, prefix: str = "sample") -> None:
    """Refuse a sample no packing can reach, naming the field.

    Raises
    ------
    ConfigError
        ``radius_spread`` outside [0, 1) (a spread ≥ 1 gives radii ≤ 0), a porosity below
        the densest packing of spheres ``1 − π/(3√2) ≈ 0.2595`` or ≥ 1, fewer than 8
        spheres, a non-positive radius or stress.
    """
    if not 0.0 <= spec.radius_spread < 1.0:
        raise ConfigError("must be in [0, 1): radii r̄·(1 ± spread) must stay > 0",
                          f"{prefix}.radius_spread", spec.radius_spread)
    if not spec.radius_mean > 0:
        raise ConfigError("must be > 0", f"{prefix}.radius_mean", spec.radius_mean)
    if not DENSEST_POROSITY <= spec.porosity < 1.0:
        raise ConfigError(
            f"cannot be reached: no sphere packing is denser than porosity "
            f"{DENSEST_POROSITY:.4f} (Kepler–Hales)", f"{prefix}.porosity", spec.porosity)
    if spec.n_spheres < 8:
        raise ConfigError("must be >= 8", f"{prefix}.n_spheres", spec.n_spheres)
    if not spec.stress > 0:
        raise ConfigError("must be > 0", f"{prefix}.stress", spec.stress)


@dataclass(frozen=True)
class Sample:
    """A compacted cubic sample occupying ``[0, edge]³``.

    Attributes
    ----------
    position : float64 (n, 3), m
    radius : float64 (n,), m
    edge : float, m
    porosity : float
        ``1 − Σ (4/3)π r³ / edge³``.
    stress : float64 (3,), Pa
        Wall stresses σ_xx, σ_yy, σ_zz (compression positive).
    coordination : float
        Mean contacts per sphere, wall contacts included (in a flipped packing each wall
        contact becomes a contact with the sphere's mirror image).
    max_overlap : float
        Largest overlap over the smaller radius (wall contacts: twice the wall overlap,
        the overlap with the mirror image).
    unbalanced : float
    steps : int; wall_time : float, s
    spec : SampleSpec

    What is flipped is :meth:`flip_set`: these spheres and the seam spheres that fill the
    holes of their wall layers (:mod:`geosim.packing.seams`).
    """

    position: np.ndarray
    radius: np.ndarray
    edge: float
    porosity: float
    stress: np.ndarray
    coordination: float
    max_overlap: float
    unbalanced: float
    steps: int
    wall_time: float
    spec: SampleSpec = field(repr=False)
    _seams: tuple | None = field(default=None, repr=False, compare=False)

    @property
    def n(self) -> int:
        return int(self.radius.shape[0])

    def seam_set(self) -> tuple[np.ndarray, np.ndarray]:
        """The seam spheres (position (m, 3), radius (m,)), centred on the cube's faces,
        edges and corners in the holes of its wall layers; computed once, deterministic."""
        if self._seams is None:
            from geosim.packing.seams import seam_spheres

            s = self.spec
            lo, hi = s.radius_mean * (1 - s.radius_spread), s.radius_mean * (1 + s.radius_spread)
            object.__setattr__(self, "_seams", seam_spheres(self.position, self.radius,
                                                            self.edge, lo, hi))
        return self._seams

    def flip_set(self, seams: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Position and radius of what is flipped: the sample and (``seams``) its seam
        spheres."""
        if not seams:
            return self.position, self.radius
        p, r = self.seam_set()
        return np.concatenate([self.position, p]), np.concatenate([self.radius, r])

    @property
    def flip_porosity(self) -> float:
        """Porosity of the cube with its seam spheres counted by their share inside it
        (1/2 on a face, 1/4 on an edge, 1/8 on a corner): the porosity of the flipped
        tiling."""
        from geosim.packing.seams import fraction_inside

        p, r = self.seam_set()
        solid = float(np.sum(4.0 / 3.0 * math.pi * self.radius**3)) + float(
            np.sum(fraction_inside(p, self.edge) * 4.0 / 3.0 * math.pi * r**3))
        return 1.0 - solid / self.edge**3


def draw_radii(rng: np.random.Generator, n: int, mean: float, spread: float) -> np.ndarray:
    """Radii uniform in ``mean·[1 − spread, 1 + spread]``, float64 (n,), m."""
    return mean * (1.0 + spread * rng.uniform(-1.0, 1.0, n))


def _lattice_start(rng: np.random.Generator, radius: np.ndarray, edge: float, scale: float):
    """Centres on a jittered cubic lattice; spheres of radius ``scale·r`` do not overlap."""
    n = radius.shape[0]
    m = int(math.ceil(n ** (1.0 / 3.0)))
    a = edge / m
    sites = rng.permutation(m**3)[:n]
    ijk = np.stack(np.unravel_index(sites, (m, m, m)), axis=1).astype(float)
    free = np.maximum(0.5 * a - scale * radius, 0.0)[:, None]
    return (ijk + 0.5) * a + free * rng.uniform(-1.0, 1.0, (n, 3)), a


def _wall_stress(walls: Walls, edge_now: np.ndarray) -> np.ndarray:
    """Compressive stress on each pair of opposite walls (Pa, (3,))."""
    f = np.abs(np.einsum("ij,ij->i", walls.out_force, walls.normal))
    area = np.array([edge_now[1] * edge_now[2], edge_now[0] * edge_now[2],
                     edge_now[0] * edge_now[1]])
    return 0.5 * (f[0::2] + f[1::2]) / area


def pressure_stiffness(solver: DESolver, volume: float) -> float:
    """``dp/d ln a = (1/3V) Σ_c K_n,c·l_c²`` over sphere and wall contacts in overlap (Pa)."""
    s, nl, m = solver.state, solver.nl, solver.materials
    i, j = nl.pair_i[: nl.n_pairs], nl.pair_j[: nl.n_pairs]
    d = np.linalg.norm(s.pos[j] - s.pos[i], axis=1)
    ri, rj = s.radius[i], s.radius[j]
    on = d < ri + rj
    ki = 2.0 * m.young[s.material[i[on]]] * ri[on]
    kj = 2.0 * m.young[s.material[j[on]]] * rj[on]
    total = float(np.sum(ki * kj / (ki + kj) * (ri[on] + rj[on]) ** 2))
    if solver.walls is not None and nl.n_wc:
        w = solver.walls
        ws, wi = nl.wall_sphere[: nl.n_wc], nl.wall_id[: nl.n_wc]
        dist = np.einsum("ij,ij->i", s.pos[ws] - w.point[wi], w.normal[wi])
        on = dist < s.radius[ws]
        r = s.radius[ws[on]]
        ks = 2.0 * m.young[s.material[ws[on]]] * r
        kw = 2.0 * m.young[w.material[wi[on]]] * r
        total += float(np.sum(ks * kw / (ks + kw) * r**2))
    return total / (3.0 * volume)


def _materials(spec: SampleSpec, friction: float, damping: float):
    """Sphere material 0 (friction in degrees) and a rigid frictionless wall material 1."""
    return make_materials(
        young=[spec.kn, WALL_STIFFNESS_FACTOR * spec.kn], stiffness_ratio=spec.ks_kn,
        friction_deg=[friction, 0.0], density=spec.density, damping=damping,
        rolling_stiffness=[spec.rolling_stiffness, 0.0],
        rolling_plastic=[spec.rolling_plastic, 0.0])


def make_sample(spec: SampleSpec, max_steps: int = 200_000, unbalanced_tol: float = 0.01,
                stress_tol: float = 0.01, growth_rate: float = 2e-4,
                damping: float = 0.7) -> Sample:
    """Generate and compact the initial sample of :class:`SampleSpec` (see module notes).

    Parameters
    ----------
    spec : SampleSpec
    max_steps : int
        Step budget of the whole compaction.
    unbalanced_tol : float
        Unbalanced-force ratio of the final equilibrium.
    stress_tol : float
        Relative error of the mean wall stress at the end.
    growth_rate : float
        Largest ``Δ ln a`` per step of the free growth.
    damping : float
        Cundall damping used while generating (the result is static; a high value only
        makes it settle sooner). The spec's own damping is recorded for later stages.

    Returns
    -------
    Sample

    Raises
    ------
    PackingError
        If even frictionless compaction under σ0 stays looser than the target porosity,
        or the step budget runs out.
    """
    t0 = time.perf_counter()
    rng = np.random.default_rng(spec.seed)
    r_nom = draw_radii(rng, spec.n_spheres, spec.radius_mean, spec.radius_spread)
    v_solid = float(np.sum(4.0 / 3.0 * math.pi * r_nom**3))
    edge = (v_solid / (1.0 - spec.porosity)) ** (1.0 / 3.0)
    a0 = 0.6
    pos, _ = _lattice_start(rng, r_nom, edge, a0)
    # grow frictionless first: the densest random state is the limit of the method
    mats = _materials(spec, 0.0, damping)
    # mass and inertia stay those of the full-size spheres: the time step only shrinks
    # as the radii (and stiffnesses) grow, so the first step is safe throughout.
    state = make_state(pos, r_nom, mats, 0)
    walls = box_walls(np.zeros(3), np.full(3, edge), material=1)
    skin = 0.25 * spec.radius_mean
    solver_dt = _safe_dt(state, mats, r_nom)
    state.radius[:] = a0 * r_nom
    solver = DESolver(state, mats, walls, dt=solver_dt, gravity=(0, 0, 0), skin=skin,
                      sort_every=0)
    volume = edge**3
    sigma0 = spec.stress
    ln_a = math.log(a0)
    ln_a_build = ln_a
    g_max = growth_rate
    kappa = 0.05
    k_p = 0.0
    phase = "grow"
    steps = 0
    n_check = 50
    p = 0.0
    unb = np.inf
    por = 1.0
    rmax = float(r_nom.max())
    while steps < max_steps:
        if (math.exp(ln_a) - math.exp(ln_a_build)) * 2.0 * rmax > 0.4 * skin:
            solver.nl.invalidate()
        if solver.update_neighbours():
            ln_a_build = ln_a
        solver.compute_forces()
        p = float(_wall_stress(walls, np.full(3, edge)).mean())
        if steps % n_check == 0:
            k_p = pressure_stiffness(solver, volume)
        check = steps % n_check == n_check - 1
        if check:
            unb = unbalanced_force(state, mats, solver.nl, walls, (0.0, 0.0, 0.0))
        solver.advance()
        steps += 1
        # radius-scale servo: free growth at g_max, proportional control near sigma0
        servo = g_max if k_p <= 0 else kappa * (sigma0 - p) / k_p
        if phase == "grow":
            dln = min(g_max, servo) if p > 0.5 * sigma0 else g_max
        else:
            dln = min(max(servo, -g_max), g_max)
        ln_a += dln
        state.radius[:] = math.exp(ln_a) * r_nom
        if not check:
            continue
        por = 1.0 - math.exp(3 * ln_a) * (1.0 - spec.porosity)
        if steps % 1000 == 0:
            log.debug("sample step %d (%s): porosity %.4f p %.4g unbalanced %.3g", steps,
                      phase, por, p, unb)
        if phase == "grow":
            jammed = p > 0.95 * sigma0 and unb < 0.02
            # target porosity reached frictionless, or jammed short of it but inside the
            # tolerance: switch friction on and load
            if (por <= spec.porosity + 0.75 * spec.porosity_tol
                    or (jammed and por <= spec.porosity + spec.porosity_tol)):
                solver.materials = mats = _materials(spec, spec.friction, damping)
                phase = "load"
                log.info("sample: porosity %.4f reached at step %d, p = %.3g Pa%s", por,
                         steps, p, " (jammed)" if jammed else "")
            elif jammed:
                raise PackingError(
                    f"target porosity {spec.porosity:.4f} cannot be reached: frictionless "
                    f"compaction under {sigma0:g} Pa jams at {por:.4f} "
                    f"(radius spread {spec.radius_spread:g})")
        elif unb < unbalanced_tol and abs(p - sigma0) < stress_tol * sigma0:
            break
    else:
        raise PackingError(f"sample compaction did not converge in {max_steps} steps "
                           f"(phase {phase}, porosity {por:.4f}, p = {p:.4g} Pa, "
                           f"unbalanced {unb:.3g})")
    if por < spec.porosity - spec.porosity_tol:
        raise PackingError(
            f"target porosity {spec.porosity:.4f} is looser than the sample jams at under "
            f"{sigma0:g} Pa with friction {spec.friction:g}°: got {por:.4f}")
    a = math.exp(ln_a)
    counts = contact_counts(state, solver.nl, walls, with_walls=True)
    ov = _max_overlap(state, solver.nl, walls)
    por = 1.0 - a**3 * (1.0 - spec.porosity)
    # undo the radius scale: positions / a, radii = drawn radii; stresses are unchanged
    sample = Sample(position=state.pos / a, radius=r_nom.copy(), edge=edge / a, porosity=por,
                    stress=_wall_stress(walls, np.full(3, edge)), coordination=float(
                        counts.mean()), max_overlap=ov, unbalanced=float(unb), steps=steps,
                    wall_time=time.perf_counter() - t0, spec=spec)
    # ids: the solver does not reorder (sort_every=0), so order is the drawn order
    log.info("sample: n=%d porosity=%.4f Z=%.3f p=%s in %d steps, %.1f s", sample.n, por,
             sample.coordination, sample.stress, steps, sample.wall_time)
    return sample


def _safe_dt(state, mats, r_full) -> float:
    from geosim.dem import critical_time_step

    state.radius[:] = r_full
    dt = 0.7 * critical_time_step(state, mats, coordination=14.0)
    return float(dt)


def _max_overlap(state, nl, walls) -> float:
    """Largest overlap / smaller radius; a wall overlap counts twice (mirror image)."""
    i, j = nl.pair_i[: nl.n_pairs], nl.pair_j[: nl.n_pairs]
    d = np.linalg.norm(state.pos[j] - state.pos[i], axis=1)
    rel = (state.radius[i] + state.radius[j] - d) / np.minimum(state.radius[i],
                                                               state.radius[j])
    best = float(rel.max(initial=0.0))
    if walls is not None and nl.n_wc:
        ws, wi = nl.wall_sphere[: nl.n_wc], nl.wall_id[: nl.n_wc]
        dist = np.einsum("ij,ij->i", state.pos[ws] - walls.point[wi], walls.normal[wi])
        best = max(best, float((2.0 * (state.radius[ws] - dist) / state.radius[ws]).max(
            initial=0.0)))
    return max(best, 0.0)
