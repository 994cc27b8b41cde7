"""Hard cases of the sphere–facet contact with one sphere on fixed facets (issue 5, item 3).

The sphere is integrated by the DE central-difference step in ``geosim.interface._testing``;
the facets are the four-triangles-per-quad split of a shell plate (vertices shared by four
and by eight facets) and a diagonal triangulation (interior vertices shared by six).
"""

from __future__ import annotations

import numpy as np
import pytest

from geosim.interface import interface_stiffness, interface_time_step
from geosim.interface._testing import quad_plate, run_sphere, triangle_plate, two_materials

R = 0.05
MASS = 2600.0 * 4.0 / 3.0 * np.pi * R**3
WEIGHT = 9.81 * MASS
MATS = two_materials()  # Table III: 0.75e9 Pa for spheres and interface, α = 0.02, 35°
K_N = float(interface_stiffness([R], [0], MATS, 1)[0, 0])
DT_CRIT = interface_time_step(np.array([MASS]), np.array([R]), np.zeros(1, int), MATS, 1)

PLATES = {"quad4 split": lambda: quad_plate(4, 1.0), "triangles": lambda: triangle_plate(4, 1.0)}


@pytest.mark.parametrize("plate", list(PLATES))
@pytest.mark.parametrize("angle_deg", [45.0, 17.0])
def test_sliding_then_rolling_across_edges_and_vertices(plate, angle_deg):
    # 45°: straight through the quad centres and corners, along facet edges; 17°: across
    # edges at a generic angle. Friction turns sliding into rolling within the run.
    nodes, fac = PLATES[plate]()
    d = np.array([np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg)), 0.0])
    x0 = np.array([0.1, 0.1, R - WEIGHT / K_N])
    out = run_sphere(fac, nodes, x0, 2.0 * d, R, MASS, MATS, 0.3 * DT_CRIT, 2500)
    travelled = np.linalg.norm(out["x"][-1, :2] - x0[:2])
    assert travelled > 0.35  # crossed several quads: edges, centre nodes and corners
    fz = out["f"][:, 2]
    assert np.all(np.abs(fz - WEIGHT) <= 0.01 * WEIGHT)
    # the flat-mesh design is exact: no jump at all beyond rounding
    assert np.max(np.abs(fz - WEIGHT)) <= 1e-6 * WEIGHT
    assert np.max(out["n_contacts"]) >= 2  # duplicated contacts did occur on the way
    w = out["v"][-1]
    assert abs(np.linalg.norm(w) - 5.0 / 7.0 * 2.0) < 0.02  # rolling: v = 5/7 v0


@pytest.mark.parametrize("where", ["vertex6", "edge", "vertex8", "centre4"])
def test_resting_on_vertex_or_edge_carries_its_weight(where):
    if where in ("vertex6", "edge"):
        nodes, fac = triangle_plate(4, 1.0)
        xy = (0.5, 0.5) if where == "vertex6" else (0.5, 0.375)  # edge x = 0.5
    else:
        nodes, fac = quad_plate(4, 1.0)
        xy = (0.5, 0.5) if where == "vertex8" else (0.625, 0.625)
    out = run_sphere(fac, nodes, (xy[0], xy[1], R + 2e-6), (0, 0, 0), R, MASS, MATS,
                     0.3 * DT_CRIT, 1500, damping=0.3)
    itf = out["itf"]
    assert itf.n_contacts >= 2  # every facet at the feature reports the contact
    np.testing.assert_allclose(out["f"][-1], [0, 0, WEIGHT], atol=1e-3 * WEIGHT)
    np.testing.assert_allclose(out["node_f"][-1], -out["f"][-1], atol=1e-9 * WEIGHT)
    # one contact's stiffness, not n_d of them: the overlap is m·g/K_n
    overlap = R - out["x"][-1, 2]
    np.testing.assert_allclose(overlap, WEIGHT / K_N, rtol=1e-3)


def _leapfrog_1d(z0, vz0, dt, n):
    """Reference: the same central-difference step for a point on a linear spring floor."""
    z, v = z0, vz0
    for _ in range(n):
        f = K_N * (R - z) if z < R else 0.0
        v += dt * f / MASS
        z += dt * v
    return v


@pytest.mark.parametrize("safety", [0.8, 0.2])
@pytest.mark.parametrize("speed", [10.0, 100.0])
@pytest.mark.parametrize("target", ["vertex8", "surface", "oblique"])
def test_fast_sphere_does_not_tunnel(safety, speed, target):
    nodes, fac = quad_plate(4, 1.0)
    # the automatic step: eq. 21 with the interface stiffness, times a safety factor
    dt = safety * DT_CRIT
    xy, d = {"vertex8": ((0.5, 0.5), (0, 0, -1.0)), "surface": ((0.3, 0.41), (0, 0, -1.0)),
             "oblique": ((0.3, 0.41), (0.6, 0.3, -0.74))}[target]
    d = np.asarray(d) / np.linalg.norm(d)
    x0 = (xy[0], xy[1], R + 3.3 * speed * dt * abs(d[2]))
    t_contact = np.pi * np.sqrt(MASS / K_N)
    n = int((8 * dt + 2 * t_contact) / dt) + 20
    out = run_sphere(fac, nodes, x0, speed * d, R, MASS, MATS, dt, n, gravity=(0, 0, 0),
                     skin=0.2 * R)
    assert np.all(np.isfinite(out["x"])) and np.all(np.isfinite(out["f"]))
    assert out["x"][:, 2].min() > 0.5 * R  # never near the plate's plane, let alone through
    assert out["v"][-1, 2] > 0.3 * speed * abs(d[2])  # bounced back
    assert out["itf"].n_builds >= 2  # the Verlet list followed the fast sphere
    if target != "oblique":
        # a normal impact, even on a vertex of eight facets, is exactly the 1-D spring
        # impact of the same integrator (whose rebound energy depends on the entry phase)
        ref = _leapfrog_1d(x0[2], -speed, dt, n)
        np.testing.assert_allclose(out["v"][-1, 2], ref, rtol=1e-9)
    if safety <= 0.2:
        e0 = 0.5 * MASS * speed**2
        ke = 0.5 * MASS * np.sum(out["v"] ** 2, axis=1)
        # out of contact the kinetic energy is the total: it never exceeds the impact's by
        # more than the entry-phase error of the integrator (< 3 % at 0.2 of the bound)
        assert np.max(ke) <= 1.03 * e0


def _cylinder_facets(inward: bool, r_cyl: float, n_th: int, dth: float):
    """Quads on a cylinder about the y axis (bottom at z = −r_cyl), facing the axis or away."""
    from geosim.interface import build_facets

    th = (np.arange(n_th + 1) - n_th / 2) * dth
    ys = np.arange(5) * 0.1
    T, Y = np.meshgrid(th, ys, indexing="ij")
    nodes = np.column_stack([r_cyl * np.sin(T.ravel()), Y.ravel(), -r_cyl * np.cos(T.ravel())])
    i, j = np.meshgrid(np.arange(n_th), np.arange(4), indexing="ij")
    a = (i * 5 + j).ravel()
    q = np.column_stack([a, a + 5, a + 6, a + 1])  # right-hand normal points to the axis
    fac = build_facets(q if inward else q[:, ::-1], material=1)
    return nodes, fac


@pytest.mark.parametrize("inward", [True, False], ids=["concave", "convex"])
def test_curved_mesh_force_has_no_jumps(inward):
    # A sphere moved (kinematically) along a circle across the edges of a faceted cylinder.
    # Exact bounds: the overlap is δ0 where the sphere is over a node (on the cylinder) and
    # δ0 ± the chord sag over a facet's middle; a duplicated contact at a concave edge
    # would double the force, a lost one at a convex edge would drop it.
    from geosim.interface import Interface, interface_forces

    r_cyl, dth, d0 = 2.0, np.radians(3.0), 2e-3
    nodes, fac = _cylinder_facets(inward, r_cyl, 8, dth)
    itf = Interface(fac, skin=0.01)
    rc = r_cyl - (R - d0) if inward else r_cyl + (R - d0)
    sag = r_cyl * (1 - np.cos(dth / 2))
    f = np.zeros((1, 3))
    t = np.zeros((1, 3))
    nf = np.zeros_like(nodes)
    mag = []
    for th in np.linspace(-np.radians(9.0), np.radians(9.0), 901):
        pos = np.array([[rc * np.sin(th), 0.17, -rc * np.cos(th)]])
        f[:] = 0
        interface_forces(itf, nodes, 0 * nodes, pos, 0 * pos, 0 * pos, np.array([R]),
                         np.zeros(1, np.int32), np.ones(1, bool), MATS, 1e-6, f, t, nf)
        mag.append(np.linalg.norm(f))
    mag = np.array(mag)
    lo, hi = (d0, d0 + sag) if inward else (d0 - sag, d0)
    assert np.all(mag >= K_N * lo * (1 - 1e-9)) and np.all(mag <= K_N * hi * (1 + 1e-9))
    # Lipschitz: the largest change between neighbouring positions is that of the smooth
    # chord distance (slope ≤ tan(dθ/2) per unit arc), never a jump
    ds = rc * np.radians(18.0) / 900
    assert np.max(np.abs(np.diff(mag))) <= 1.05 * K_N * np.tan(dth / 2) * ds
