"""Material parameter tables for the finite elements.

Elements carry an integer ``material_id`` into a :class:`MaterialTable`: one float64 array per
parameter, indexed by id (structure of arrays, never a packed positional matrix), so the
Numba kernels read ``E[mid]``, ``nu[mid]`` ... directly.

Sign convention: tension positive (stress and strain), SI units (Pa, kg/m^3, rad).

Kinds
-----
``ELASTIC`` (0)
    Isotropic linear elastic, Hooke's law in rate form.
``MOHR_COULOMB`` (1)
    Perfectly plastic Mohr-Coulomb with cohesion ``c``, friction angle ``phi``, dilatancy
    angle ``psi`` (non-associated when ``psi != phi``) and a tension cut-off ``tension`` on the
    major principal stress; small-strain incremental return in principal stresses with
    plane, edge and apex returns (de Souza Neto, Peric & Owen 2008, ch. 8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geosim.errors import ConfigError

ELASTIC = 0
MOHR_COULOMB = 1
KIND_NAMES = {"elastic": ELASTIC, "mohr_coulomb": MOHR_COULOMB}


@dataclass(frozen=True)
class Material:
    """One material, plain Python numbers, SI units.

    Parameters
    ----------
    E : float, Pa
        Young's modulus, > 0.
    nu : float
        Poisson's ratio, -1 < nu < 0.5.
    rho : float, kg/m^3
        Density (physical lumped mass and gravity); >= 0.
    kind : {"elastic", "mohr_coulomb"}
    c : float, Pa
        Cohesion (Mohr-Coulomb), >= 0.
    phi, psi : float, degrees
        Friction and dilatancy angles (Mohr-Coulomb), 0 <= psi <= phi < 90.
    tension : float or None, Pa
        Tension cut-off on the major principal stress; ``None`` means the apex
        ``c cot(phi)`` (no cut-off below the Mohr-Coulomb apex). Must not exceed the apex.
    name : str
        For messages only.
    """

    E: float
    nu: float
    rho: float = 0.0
    kind: str = "elastic"
    c: float = 0.0
    phi: float = 0.0
    psi: float = 0.0
    tension: float | None = None
    name: str = ""

    def validate(self, where: str = "material") -> None:
        """Raise :class:`ConfigError` naming the parameter if the material is not admissible."""
        if self.kind not in KIND_NAMES:
            raise ConfigError(f"kind must be one of {sorted(KIND_NAMES)}", f"{where}.kind", self.kind)
        if not (math.isfinite(self.E) and self.E > 0):
            raise ConfigError("Young's modulus must be > 0", f"{where}.E", self.E)
        if not (-1.0 < self.nu < 0.5):
            raise ConfigError("Poisson's ratio must satisfy -1 < nu < 0.5", f"{where}.nu", self.nu)
        if not (self.rho >= 0):
            raise ConfigError("density must be >= 0", f"{where}.rho", self.rho)
        if self.kind == "mohr_coulomb":
            if not self.c >= 0:
                raise ConfigError("cohesion must be >= 0", f"{where}.c", self.c)
            if not 0 <= self.phi < 90:
                raise ConfigError("friction angle must be in [0, 90) degrees", f"{where}.phi", self.phi)
            if not 0 <= self.psi <= self.phi:
                raise ConfigError("dilatancy angle must be in [0, phi]", f"{where}.psi", self.psi)
            if self.c == 0 and self.phi == 0:
                raise ConfigError("Mohr-Coulomb needs c > 0 or phi > 0", f"{where}.c", self.c)
            apex = _apex(self.c, self.phi)
            if self.tension is not None and not (self.tension <= apex and self.tension > -np.inf):
                raise ConfigError(
                    f"tension cut-off must not exceed the apex c*cot(phi) = {apex:g} Pa",
                    f"{where}.tension",
                    self.tension,
                )


def _apex(c: float, phi_deg: float) -> float:
    s = math.sin(math.radians(phi_deg))
    return math.inf if s == 0 else c * math.cos(math.radians(phi_deg)) / s


@dataclass(frozen=True)
class MaterialTable:
    """Material parameters as arrays indexed by material id (what the kernels read).

    Attributes (all shape (n_mat,))
    -------------------------------
    kind : int64, ``ELASTIC`` or ``MOHR_COULOMB``
    E, nu, rho : float64 (Pa, -, kg/m^3)
    K, G : float64, Pa, bulk and shear moduli
    c : float64, Pa
    sin_phi, cos_phi, sin_psi : float64
    tension : float64, Pa (``inf`` when absent)
    """

    kind: np.ndarray
    E: np.ndarray
    nu: np.ndarray
    rho: np.ndarray
    K: np.ndarray
    G: np.ndarray
    c: np.ndarray
    sin_phi: np.ndarray
    cos_phi: np.ndarray
    sin_psi: np.ndarray
    tension: np.ndarray
    names: tuple[str, ...] = ()

    @property
    def n(self) -> int:
        return len(self.E)

    @classmethod
    def from_materials(cls, materials: list[Material] | tuple[Material, ...]) -> MaterialTable:
        """Validate each material and pack the list into arrays (id = list position)."""
        if len(materials) == 0:
            raise ConfigError("at least one material is required", "materials", [])
        for i, m in enumerate(materials):
            m.validate(f"materials[{i}]" + (f" ({m.name})" if m.name else ""))
        f = lambda xs: np.ascontiguousarray(np.array(xs, dtype=np.float64))  # noqa: E731
        E = f([m.E for m in materials])
        nu = f([m.nu for m in materials])
        tens = []
        for m in materials:
            if m.kind == "mohr_coulomb":
                tens.append(_apex(m.c, m.phi) if m.tension is None else m.tension)
            else:
                tens.append(math.inf)
        return cls(
            kind=np.array([KIND_NAMES[m.kind] for m in materials], dtype=np.int64),
            E=E,
            nu=nu,
            rho=f([m.rho for m in materials]),
            K=E / (3.0 * (1.0 - 2.0 * nu)),
            G=E / (2.0 * (1.0 + nu)),
            c=f([m.c for m in materials]),
            sin_phi=f([math.sin(math.radians(m.phi)) for m in materials]),
            cos_phi=f([math.cos(math.radians(m.phi)) for m in materials]),
            sin_psi=f([math.sin(math.radians(m.psi)) for m in materials]),
            tension=f(tens),
            names=tuple(m.name for m in materials),
        )
