"""Discrete-element verification cases of ``geosim verify``: closed forms of the contact law.

The two-sphere collision and the sphere resting on a plane of
``tests/verification/test_dem_closed_forms.py``, run through :class:`geosim.dem.DESolver`;
the contact stiffness of each reference comes from :func:`geosim.dem.law.pair_parameters`
(eq. 6a), the function the kernels use.
"""

from __future__ import annotations

import math
import time

import numpy as np

#: Sphere and contact constants shared by the two cases (those of the tests).
SPHERE = {"E": 1e7, "stiffness_ratio": 0.5, "friction": 30.0, "rho": 2000.0, "R": 0.1}


def _normal_stiffness(young_i: float, young_j: float, r: float) -> float:
    """K_n of a sphere of modulus ``young_i`` and radius r against one of ``young_j`` (or a
    wall, r_j = r_i), N/m, by the kernels' own pair law."""
    from geosim.dem import make_materials
    from geosim.dem.law import pair_parameters

    m = make_materials([young_i, young_j], 0.5, 30.0, 1000.0)
    return float(pair_parameters(r, 0, r, 1, m.young, m.stiffness_ratio, m.tan_friction,
                                 m.rolling_stiffness, m.rolling_plastic)[0])


def _mass(inputs: dict) -> float:
    return inputs["rho"] * 4.0 / 3.0 * math.pi * inputs["R"] ** 3


def collision_reference(inputs: dict) -> float:
    """Contact duration of a head-on elastic collision, t_c = pi sqrt(m*/K_n), s."""
    k_n = _normal_stiffness(inputs["E"], inputs["E"], inputs["R"])
    return math.pi * math.sqrt(0.5 * _mass(inputs) / k_n)


def two_sphere_collision(steps_per_contact: int) -> dict:
    """Two equal spheres approach head-on at ±v0 without gravity or damping, with
    dt = t_c / ``steps_per_contact``. The contact duration is the time between the two
    crossings of the centre distance through 2R, each interpolated linearly between the
    steps that bracket it (positions are at whole steps)."""
    import geosim.dem as dem

    p = dict(SPHERE, v0=0.5, gap=1e-4, steps_per_contact=steps_per_contact)
    mats = dem.make_materials(p["E"], p["stiffness_ratio"], p["friction"], p["rho"])
    st = dem.make_state([[0, 0, 0], [2 * p["R"] + p["gap"], 0, 0]], p["R"], mats,
                        vel=[[p["v0"], 0, 0], [-p["v0"], 0, 0]])
    t_c = collision_reference(p)
    dt = t_c / steps_per_contact
    sol = dem.DESolver(st, mats, dt=dt, gravity=(0, 0, 0))
    n_steps = 3 * steps_per_contact
    crossings = []
    gap_prev = float(np.linalg.norm(st.pos[1] - st.pos[0])) - 2 * p["R"]
    t0 = time.perf_counter()
    for k in range(1, n_steps + 1):
        sol.step(1)
        gap = float(np.linalg.norm(st.pos[1] - st.pos[0])) - 2 * p["R"]
        if (gap < 0) != (gap_prev < 0):
            crossings.append((k - 1 + gap_prev / (gap_prev - gap)) * dt)
        gap_prev = gap
    wall = time.perf_counter() - t0
    value = crossings[1] - crossings[0] if len(crossings) >= 2 else float("nan")
    return {"value": value, "reference": t_c, "error": value / t_c - 1.0, "steps": n_steps,
            "wall": wall, "inputs": {**p, "dt": dt, "rebound_speed": float(st.vel[0, 0])},
            "quantity": "contact duration (s)"}


def resting_reference(inputs: dict) -> float:
    """Static overlap of a sphere resting on a wall, m g / K_n (K_n in series, eq. 6a), m."""
    k_n = _normal_stiffness(inputs["E"], inputs["E_wall"], inputs["R"])
    return _mass(inputs) * inputs["g"] / k_n


def sphere_on_plane(wall_ratio: float) -> dict:
    """A sphere settles under gravity on a plane wall of modulus ``wall_ratio`` times its
    own, with Cundall damping 0.3, for 20,000 steps at the automatic time step."""
    import geosim.dem as dem

    p = dict(SPHERE, E_wall=wall_ratio * SPHERE["E"], damping=0.3, g=9.81, steps=20_000)
    mats = dem.make_materials([p["E"], p["E_wall"]], p["stiffness_ratio"], p["friction"],
                              p["rho"], damping=p["damping"])
    st = dem.make_state([[0, 0, p["R"]]], p["R"], mats, material=0)
    walls = dem.Walls([[0, 0, 0]], [[0, 0, 1]], np.zeros(3), 1)
    sol = dem.DESolver(st, mats, walls, gravity=(0, 0, -p["g"]))
    t0 = time.perf_counter()
    sol.step(p["steps"])
    wall = time.perf_counter() - t0
    overlap = p["R"] - float(st.pos[0, 2])
    ref = resting_reference(p)
    return {"value": overlap, "reference": ref, "error": overlap / ref - 1.0,
            "steps": p["steps"], "wall": wall,
            "inputs": {**p, "dt": sol.dt, "wall_force_z": float(walls.out_force[0, 2])},
            "quantity": "static overlap (m)"}
