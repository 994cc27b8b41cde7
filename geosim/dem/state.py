"""Sphere state and contact materials as structure-of-arrays.

Conventions (SI units, z up) are written once in ``docs/validation_dem.md``:

* Contact stiffness from a modulus (Table III gives ``k_n`` in Pa). Each sphere carries a
  *per-sphere* stiffness ``k_i = 2·E_i·r_i`` (N/m); two bodies in contact combine in series
  (eq. 6a), ``K_n = k_i·k_j/(k_i + k_j) = 2·E_i·r_i·E_j·r_j/(E_i·r_i + E_j·r_j)``, which is
  YADE's ``Ip2_FrictMat_FrictMat_FrictPhys``. Shear: ``k_s,i = α_i·k_i`` in series (eq. 6b).
  A rigid wall contacts a sphere as if it were a sphere of the same radius made of the
  wall material (YADE's ``Ig2_Wall_Sphere_ScGeom`` convention).
* The normal force is ``F_n = K_n·δ`` with the full overlap ``δ = r_i + r_j − |x_j − x_i|``
  (YADE); the paper's eq. 5 writes half of it, which amounts to halving the modulus.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from geosim.errors import ConfigError

FLOAT = np.float64
INT = np.int32

#: Shape factor of a solid sphere in I = q·m·r² (eq. 3).
SOLID_SPHERE_Q = 0.4


def _vec(name: str, x, n: int | None = None) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=FLOAT)
    if a.ndim != 2 or a.shape[1] != 3 or (n is not None and a.shape[0] != n):
        want = f"({n}, 3)" if n is not None else "(n, 3)"
        raise ConfigError(f"must have shape {want}", name, a.shape)
    _check_finite(name, a)
    return a


def _check_finite(name: str, a: np.ndarray) -> None:
    """Raise naming the first non-finite entry, e.g. ``spheres.pos[3, 2]: ... got nan``."""
    bad = np.argwhere(~np.isfinite(a))
    if bad.size:
        where = ", ".join(str(int(k)) for k in bad[0])
        raise ConfigError("must be finite", f"{name}[{where}]", float(a[tuple(bad[0])]))


def _per_item(name: str, x, n: int, dtype=FLOAT) -> np.ndarray:
    a = np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=dtype), (n,)), dtype=dtype)
    if a.dtype.kind == "f":
        _check_finite(name, a)
    return a


def _check_positive(name: str, a: np.ndarray) -> None:
    bad = np.flatnonzero(~(a > 0))
    if bad.size:
        raise ConfigError("must be > 0", f"{name}[{bad[0]}]", float(a[bad[0]]))


def _check_range(name: str, a: np.ndarray, lo: float, hi: float, what: str) -> None:
    bad = np.flatnonzero(~((a >= lo) & (a < hi)))
    if bad.size:
        raise ConfigError(f"must be in {what}", f"{name}[{bad[0]}]", float(a[bad[0]]))


@dataclass(frozen=True)
class Materials:
    """Contact materials, one entry per material id (all arrays shape ``(n_mat,)``).

    Attributes
    ----------
    young : float64, Pa
        Contact modulus ``k_n`` of Table III; per-sphere stiffness ``2·young·r`` (N/m).
    stiffness_ratio : float64, -
        ``α = k_s/k_n`` (Table III).
    friction_angle : float64, rad
        Interparticle friction angle φ; a contact uses ``tan(min(φ_i, φ_j))`` (eq. 7).
    rolling_stiffness : float64, -
        β of eq. 9, ``k_r = β·K_s·r²``; a pair uses the smaller of the two.
    rolling_plastic : float64, -
        η of eq. 10, ``|M_pl| = η·r·|F_n|``; a pair uses the smaller of the two.
    density : float64, kg/m³
        Solid density (walls: any positive value, unused).
    damping : float64, -
        Cundall non-viscous damping ``c_f = c_m`` of eqs. 27–28, in [0, 1).
    tan_friction : float64, -
        ``tan(friction_angle)``, derived.
    """

    young: np.ndarray
    stiffness_ratio: np.ndarray
    friction_angle: np.ndarray
    rolling_stiffness: np.ndarray
    rolling_plastic: np.ndarray
    density: np.ndarray
    damping: np.ndarray
    tan_friction: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        n = np.asarray(self.young).reshape(-1).shape[0]
        if n == 0:
            raise ConfigError("needs at least one material", "materials", 0)
        for name in ("young", "stiffness_ratio", "friction_angle", "rolling_stiffness",
                     "rolling_plastic", "density", "damping"):
            object.__setattr__(self, name, _per_item(f"materials.{name}", getattr(self, name), n))
        _check_positive("materials.young", self.young)
        _check_positive("materials.stiffness_ratio", self.stiffness_ratio)
        _check_positive("materials.density", self.density)
        _check_range("materials.friction_angle", self.friction_angle, 0.0, np.pi / 2,
                     "[0°, 90°) (radians)")
        _check_range("materials.damping", self.damping, 0.0, 1.0, "[0, 1)")
        _check_range("materials.rolling_stiffness", self.rolling_stiffness, 0.0, np.inf,
                     "[0, inf)")
        _check_range("materials.rolling_plastic", self.rolling_plastic, 0.0, np.inf,
                     "[0, inf)")
        object.__setattr__(self, "tan_friction", np.tan(self.friction_angle))

    @property
    def n_mat(self) -> int:
        return int(self.young.shape[0])

    @property
    def has_rolling(self) -> bool:
        """True when some material has a rolling stiffness β > 0 (eqs. 8–12 active)."""
        return bool(np.any(self.rolling_stiffness > 0))


def make_materials(
    young,
    stiffness_ratio,
    friction_deg,
    density,
    damping=0.0,
    rolling_stiffness=0.0,
    rolling_plastic=0.0,
) -> Materials:
    """Build :class:`Materials` from scalars or per-material sequences.

    Parameters
    ----------
    young : float or array (n_mat,), Pa
        Contact modulus ``k_n`` (Table III).
    stiffness_ratio : float or array, -
        ``α = k_s/k_n``.
    friction_deg : float or array, degrees
        Friction angle, in [0, 90).
    density : float or array, kg/m³
    damping : float or array, -
        Cundall damping in [0, 1).
    rolling_stiffness, rolling_plastic : float or array, -
        β (eq. 9) and η (eq. 10); 0 switches rolling resistance off.

    Raises
    ------
    ConfigError
        Naming the field and the first bad value.
    """
    arrays = [np.atleast_1d(np.asarray(v, dtype=FLOAT)) for v in
              (young, stiffness_ratio, friction_deg, density, damping, rolling_stiffness,
               rolling_plastic)]
    n = max(a.shape[0] for a in arrays)
    arrays = [np.broadcast_to(a, (n,)).copy() for a in arrays]
    fr = arrays[2]
    bad = np.flatnonzero(~((fr >= 0) & (fr < 90)))
    if bad.size:
        raise ConfigError("must be in [0°, 90°)", f"materials.friction_angle[{bad[0]}]",
                          float(fr[bad[0]]))
    return Materials(young=arrays[0], stiffness_ratio=arrays[1],
                     friction_angle=np.deg2rad(fr), density=arrays[3], damping=arrays[4],
                     rolling_stiffness=arrays[5], rolling_plastic=arrays[6])


@dataclass
class DEState:
    """Spheres as structure-of-arrays (n spheres).

    Attributes
    ----------
    pos, vel, angvel : float64 (n, 3), m, m/s, rad/s
        Position at step n, translational and angular velocity at step n − 1/2.
    force, torque : float64 (n, 3), N, N·m
        Accumulators; contact kernels and the interface ADD into them; the integrator
        consumes them and resets them to zero.
    radius, mass, inertia : float64 (n,), m, kg, kg·m²
        ``inertia = q·mass·radius²`` (eq. 3).
    material : int32 (n,)
        Index into :class:`Materials`.
    active : bool (n,)
        Inactive spheres (removed by a void stage or lost from the domain) take no part.
    ids : int64 (n,)
        Original index of each sphere; spatial sorting permutes all arrays together.
    """

    pos: np.ndarray
    vel: np.ndarray
    angvel: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    material: np.ndarray
    active: np.ndarray
    ids: np.ndarray

    @property
    def n(self) -> int:
        return int(self.radius.shape[0])

    @property
    def n_active(self) -> int:
        return int(np.count_nonzero(self.active))

    def permute(self, perm: np.ndarray) -> None:
        """Reorder every per-sphere array in place by ``new[k] = old[perm[k]]``."""
        for name in ("pos", "vel", "angvel", "force", "torque", "radius", "mass", "inertia",
                     "material", "active", "ids"):
            a = getattr(self, name)
            a[...] = a[perm]


def make_state(
    pos,
    radius,
    materials: Materials,
    material=0,
    vel=None,
    angvel=None,
    shape_factor: float = SOLID_SPHERE_Q,
) -> DEState:
    """Build a validated :class:`DEState`; mass from density, inertia by eq. 3.

    Parameters
    ----------
    pos : array (n, 3), m
    radius : float or array (n,), m, > 0
    materials : Materials
    material : int or array (n,)
        Material id of each sphere.
    vel, angvel : array (n, 3), optional
        Initial velocities (m/s, rad/s); zero by default.
    shape_factor : float
        q of eq. 3 (0.4 for a solid sphere).

    Raises
    ------
    ConfigError
        Naming the field: non-positive radius, unknown material id, bad shapes.
    """
    pos = _vec("spheres.pos", pos)
    n = pos.shape[0]
    radius = _per_item("spheres.radius", radius, n)
    _check_positive("spheres.radius", radius)
    material = _per_item("spheres.material", material, n, dtype=INT)
    bad = np.flatnonzero((material < 0) | (material >= materials.n_mat))
    if bad.size:
        raise ConfigError(f"must be a material id in [0, {materials.n_mat})",
                          f"spheres.material[{bad[0]}]", int(material[bad[0]]))
    if not shape_factor > 0:
        raise ConfigError("must be > 0", "spheres.shape_factor", shape_factor)
    vel = np.zeros((n, 3)) if vel is None else _vec("spheres.vel", vel, n).copy()
    angvel = np.zeros((n, 3)) if angvel is None else _vec("spheres.angvel", angvel, n).copy()
    mass = materials.density[material] * (4.0 / 3.0) * np.pi * radius**3
    inertia = shape_factor * mass * radius**2
    return DEState(pos=pos.copy(), vel=vel, angvel=angvel, force=np.zeros((n, 3)),
                   torque=np.zeros((n, 3)), radius=radius.copy(), mass=mass, inertia=inertia,
                   material=material.copy(), active=np.ones(n, dtype=np.bool_),
                   ids=np.arange(n, dtype=np.int64))
