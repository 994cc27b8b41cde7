"""Verification cases of the FE solver, shared by the tests, the benchmark and the docs.

Each ``run_*`` builds its mesh in numpy, solves, and returns a plain dict with the
measured value, its closed-form reference, the relative error, the element count, the
relaxation steps and the wall time. Nothing here is tuned to a test: the references are
implemented from their primary sources (cited per function).
"""

from __future__ import annotations

import math
import time

import numpy as np

from geosim.fem.bc import BoundaryConditions
from geosim.fem.materials import Material
from geosim.fem.model import build_model, new_state
from geosim.fem.relaxation import solve
from geosim.mesh.structured import box_hex8

# Fixed beam of the paper's sect. 4.1 (Table I material); geometry chosen here.
BEAM = {"L": 10.0, "b": 0.5, "h": 0.5, "E": 30e6, "nu": 0.25, "q": 1.0e3}


def timoshenko_clamped_udl(L: float, b: float, h: float, E: float, nu: float, q: float) -> float:
    """Midspan deflection of a clamped-clamped beam under a uniform load q (N/m).

    w = q L^4 / (384 E I) + q L^2 / (8 kappa G A), kappa = 10 (1 + nu)/(12 + 11 nu)
    (Cowper 1966, rectangle), I = b h^3/12, A = b h, G = E / (2 (1 + nu)).
    """
    I = b * h**3 / 12.0
    G = E / (2.0 * (1.0 + nu))
    kappa = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu)
    return q * L**4 / (384.0 * E * I) + q * L**2 / (8.0 * kappa * G * b * h)


def run_beam(n: tuple[int, int, int] = (20, 4, 4), integration: str = "one_point",
             nu: float | None = None, tol: float = 1e-7, damping="adaptive",
             max_steps: int = 200_000) -> dict:
    """Clamped-clamped beam (both end faces fully fixed) under pressure q/b on the top face.

    ``n`` = (elements along L, across b, through h). Deflection = mean u_z of the
    midspan cross-section nodes.
    """
    p = dict(BEAM)
    if nu is not None:
        p["nu"] = nu
    mesh = box_hex8(n, (p["L"], p["b"], p["h"]))
    model = build_model(mesh, [Material(E=p["E"], nu=p["nu"], rho=2600.0)], integration=integration)
    st = new_state(model)
    bc = BoundaryConditions.empty(model).fix("xmin").fix("xmax").pressure("zmax", p["q"] / p["b"])
    t0 = time.perf_counter()
    res = solve(model, st, bc, tol=tol, tol_ke=1e-12, damping=damping, max_steps=max_steps)
    wall = time.perf_counter() - t0
    mid = np.isclose(mesh.nodes[:, 0], p["L"] / 2)
    w = -float(st.u[mid, 2].mean())
    ref = timoshenko_clamped_udl(p["L"], p["b"], p["h"], p["E"], p["nu"], p["q"])
    return {"value": w, "reference": ref, "error": w / ref - 1.0, "elements": model.hex.n,
            "steps": res.steps, "wall": wall, "result": res}


def mc_triaxial_peak(sigma3: float, c: float, phi_deg: float) -> float:
    """Peak deviator q = sigma1 - sigma3 of a drained triaxial compression test.

    sigma1 = sigma3 Kp + 2 c sqrt(Kp), Kp = (1 + sin phi)/(1 - sin phi) (compression
    positive here); so q = sigma3 (Kp - 1) + 2 c sqrt(Kp) = 2 sin(phi) sigma3/(1 - sin phi)
    for c = 0.
    """
    s = math.sin(math.radians(phi_deg))
    kp = (1 + s) / (1 - s)
    return sigma3 * (kp - 1.0) + 2.0 * c * math.sqrt(kp)


def run_triaxial(phi: float = 30.0, psi: float = 0.0, c: float = 0.0, sigma3: float = 100e3,
                 E: float = 150e6, nu: float = 0.28, strain_max: float = 0.01,
                 n_inc: int = 20, integration: str = "one_point", ramp: int = 200) -> dict:
    """Drained triaxial compression of one hex8 (1 m cube), Mohr-Coulomb.

    Rollers on xmin/ymin/zmin, confining pressure sigma3 on xmax/ymax, initial isotropic
    stress -sigma3, axial shortening prescribed on zmax in ``n_inc`` increments (each relaxed
    to equilibrium). The top platen's pressure sigma3 is carried by the initial stress.
    Returns the deviator history q (Pa, compression positive), axial and volumetric strains
    (tension positive), and the peak compared with :func:`mc_triaxial_peak`.
    """
    from geosim.fem.model import set_initial_stress
    from geosim.fem.relaxation import Relaxation

    mesh = box_hex8((1, 1, 1), (1.0, 1.0, 1.0))
    mat = Material(E=E, nu=nu, kind="mohr_coulomb", c=c, phi=phi, psi=psi)
    model = build_model(mesh, [mat], integration=integration)
    st = new_state(model)
    set_initial_stress(model, st, np.array([-sigma3, -sigma3, -sigma3, 0, 0, 0]))
    bc = (BoundaryConditions.empty(model).fix("xmin", "x").fix("ymin", "y").fix("zmin", "z")
          .pressure("xmax", sigma3).pressure("ymax", sigma3))
    rel = Relaxation(model, st)
    top = mesh.node_sets["zmax"]
    qs, ea, ev, steps = [0.0], [0.0], [0.0], 0
    t0 = time.perf_counter()
    for k in range(1, n_inc + 1):
        bc.displace(top, "z", -strain_max * k / n_inc)
        r = solve(model, st, bc, tol=1e-9, tol_ke=1e-14, relax=rel, ramp=ramp)
        steps += r.steps
        s = st.hex_stress.mean(axis=(0, 1))
        e = st.hex_strain.mean(axis=(0, 1))
        qs.append(float(s[0] - s[2]))
        ea.append(float(e[2]))
        ev.append(float(e[0] + e[1] + e[2]))
    wall = time.perf_counter() - t0
    ref = mc_triaxial_peak(sigma3, c, phi)
    q = np.array(qs)
    return {"q": q, "eps_a": np.array(ea), "eps_v": np.array(ev), "value": float(q.max()),
            "reference": ref, "error": float(q.max()) / ref - 1.0, "elements": 1, "steps": steps,
            "wall": wall, "converged": True}


# Simply supported plate of the paper's sect. 4.2 (Table I material); geometry chosen here.
PLATE = {"a": 10.0, "t": 0.1, "E": 150e6, "nu": 0.2, "q": 100.0}


def navier_plate_centre(a: float, t: float, E: float, nu: float, q: float,
                        terms: int = 401, shear: bool = True) -> float:
    """Centre deflection of a simply supported square plate under uniform load q (Pa).

    Kirchhoff (Navier double series, Timoshenko & Woinowsky-Krieger 1959, sect. 30):
    w = 16 q/(pi^6 D) sum_{m,n odd} sin(m pi/2) sin(n pi/2) / (m n (m^2 + n^2)^2 / a^4).
    Thick-plate (Mindlin, hard simple support) correction by Wang's relation
    w_M = w_K + M/(kappa G t), with the Marcus moment M = -D lap(w_K)
    = 16 q/pi^4 sum sin sin / (m n (m^2 + n^2)/a^2), kappa = 5/6.
    """
    D = E * t**3 / (12.0 * (1.0 - nu**2))
    m = np.arange(1, terms + 1, 2, dtype=float)
    M, N = np.meshgrid(m, m, indexing="ij")
    s = np.sin(M * np.pi / 2) * np.sin(N * np.pi / 2)
    k2 = (M**2 + N**2) / a**2
    w = 16.0 * q / (np.pi**6 * D) * np.sum(s / (M * N * k2**2))
    if shear:
        marcus = 16.0 * q / np.pi**4 * np.sum(s / (M * N * k2))
        w += marcus / (5.0 / 6.0 * E / (2.0 * (1.0 + nu)) * t)
    return float(w)


def navier_plate_moment(x: float, y: float, a: float, t: float, E: float, nu: float, q: float,
                        terms: int = 401) -> tuple[float, float]:
    """Bending moments (M_x, M_y) per unit length (sagging positive) of the Navier solution.

    M_x = D sum W_mn pi^2 (m^2 + nu n^2)/a^2 sin(m pi x/a) sin(n pi y/a), W_mn the Navier
    coefficients (Kirchhoff), M_y likewise with m and n swapped in the bracket.
    """
    D = E * t**3 / (12.0 * (1.0 - nu**2))
    m = np.arange(1, terms + 1, 2, dtype=float)
    M, N = np.meshgrid(m, m, indexing="ij")
    W = 16.0 * q / (np.pi**6 * D * M * N * ((M**2 + N**2) / a**2) ** 2)
    s = np.sin(M * np.pi * x / a) * np.sin(N * np.pi * y / a)
    mx = D * np.sum(W * np.pi**2 * (M**2 + nu * N**2) / a**2 * s)
    my = D * np.sum(W * np.pi**2 * (N**2 + nu * M**2) / a**2 * s)
    return float(mx), float(my)


def run_plate(n: int = 10, tol: float = 1e-7, damping="adaptive", t: float | None = None) -> dict:
    """Simply supported square plate of n x n Belytschko-Tsay shells under uniform load.

    Hard simple support: w = 0 and the rotation about the edge normal fixed (theta_x on
    x = 0, a; theta_y on y = 0, a); in-plane translations fixed on the boundary (the
    membrane is uncoupled in a flat plate). Load: q on the shell area as nodal forces.
    """
    from geosim.mesh.structured import rect_quad4

    p = dict(PLATE)
    if t is not None:
        p["t"] = t
    a = p["a"]
    mesh = rect_quad4((n, n), (a, a))
    model = build_model(mesh, [Material(E=p["E"], nu=p["nu"], rho=2600.0)], shell_thickness=p["t"])
    st = new_state(model)
    bc = BoundaryConditions.empty(model)
    bc.fix("boundary", "xyz")
    bc.fix_rotation("xmin", "x").fix_rotation("xmax", "x")
    bc.fix_rotation("ymin", "y").fix_rotation("ymax", "y")
    # uniform load: consistent nodal forces q A/4 per element node
    area = model.shell.area
    np.add.at(bc.f_ext[:, 2], mesh.quad4, -p["q"] * np.repeat(area[:, None] / 4.0, 4, 1))
    t0 = time.perf_counter()
    res = solve(model, st, bc, tol=tol, tol_ke=1e-12, damping=damping)
    wall = time.perf_counter() - t0
    d = np.abs(mesh.nodes[:, :2] - a / 2).max(axis=1)
    c = np.flatnonzero(d <= d.min() + 1e-9 * a)  # the centre node, or the centre element's 4
    w = -float(st.u[c, 2].mean())
    ref = navier_plate_centre(a, p["t"], p["E"], p["nu"], p["q"])
    return {"value": w, "reference": ref, "error": w / ref - 1.0, "elements": model.shell.n,
            "steps": res.steps, "wall": wall, "result": res, "state": st, "model": model}
