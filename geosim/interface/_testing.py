"""Small scenes for the interface tests: flat facet meshes and a one-sphere explicit loop.

Not part of the public API. The loop is the DE central-difference step (eqs. 1–2, 16–18)
for one sphere over fixed facets, so the interface can be tested without the coupled solver.
"""

from __future__ import annotations

import numpy as np

from geosim.dem.state import make_materials
from geosim.interface.contact import Interface, interface_forces
from geosim.interface.facets import Facets, build_facets, facets_from_mesh
from geosim.mesh.structured import rect_quad4


def quad_plate(n: int, size: float, z: float = 0.0) -> tuple[np.ndarray, Facets]:
    """An ``n × n`` flat shell plate of side ``size`` at height z, four facets per quad."""
    mesh = rect_quad4((n, n), (size, size), origin=(0.0, 0.0, z))
    return mesh.nodes, facets_from_mesh(mesh, shell_sets=("all",), material=1)


def triangle_plate(n: int, size: float, z: float = 0.0) -> tuple[np.ndarray, Facets]:
    """An ``n × n`` grid of squares, each cut along one diagonal: interior vertices have six
    facets."""
    xs = np.linspace(0.0, size, n + 1)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    nodes = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z)])
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    b, c, d = a + (n + 1), a + (n + 2), a + 1
    tris = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return nodes, build_facets(tris_fe=tris, material=1)


def two_materials(e_sphere=0.75e9, e_facet=0.75e9, ratio=0.02, friction_deg=35.0,
                  density=2600.0, beta=0.0, eta=0.0):
    """Materials with row 0 for the sphere and row 1 for the interface."""
    return make_materials(young=[e_sphere, e_facet], stiffness_ratio=ratio,
                          friction_deg=friction_deg, density=density,
                          rolling_stiffness=beta, rolling_plastic=eta)


def run_sphere(facets: Facets, nodes: np.ndarray, x0, v0, radius: float, mass: float,
               mats, dt: float, n_steps: int, gravity=(0.0, 0.0, -9.81), w0=(0, 0, 0),
               skin: float | None = None, with_rolling: bool = False,
               node_v: np.ndarray | None = None, damping: float = 0.0
               ) -> dict[str, np.ndarray]:
    """Integrate one sphere on fixed facets; record the interface force each step.

    ``damping`` is Cundall's non-viscous coefficient (eqs. 27–28): each component of the
    resultant force is reduced by ``damping·|F_i|`` against the velocity.

    Returns
    -------
    dict
        ``x`` (n_steps, 3) centre at step n, ``v`` (n_steps, 3) at n − 1/2, ``f`` and ``t``
        (n_steps, 3) interface force and torque on the sphere, ``node_f`` (n_steps, 3) sum of
        nodal forces, ``n_contacts`` (n_steps,), and the interface object under ``itf``.
    """
    itf = Interface(facets, skin=skin if skin is not None else 0.2 * radius,
                    with_rolling=with_rolling)
    inertia = 0.4 * mass * radius**2
    pos = np.array([x0], float)
    vel = np.array([v0], float)
    ang = np.array([w0], float)
    rad = np.array([radius])
    mat = np.zeros(1, np.int32)
    act = np.ones(1, bool)
    fe_v = np.zeros_like(nodes) if node_v is None else node_v
    g = np.asarray(gravity, float)
    out = {k: np.zeros((n_steps, 3)) for k in ("x", "v", "f", "t", "node_f")}
    out["n_contacts"] = np.zeros(n_steps, np.int64)
    f = np.zeros((1, 3))
    t = np.zeros((1, 3))
    nf = np.zeros_like(nodes)
    for n in range(n_steps):
        f[:] = 0.0
        t[:] = 0.0
        nf[:] = 0.0
        out["n_contacts"][n] = interface_forces(itf, nodes, fe_v, pos, vel, ang, rad, mat, act,
                                                mats, dt, f, t, nf)
        out["x"][n] = pos[0]
        out["v"][n] = vel[0]
        out["f"][n] = f[0]
        out["t"][n] = t[0]
        out["node_f"][n] = nf.sum(axis=0)
        ftot = f + mass * g
        ttot = t.copy()
        if damping:
            ftot -= damping * np.abs(ftot) * np.sign(vel + 0.5 * dt * ftot / mass)
            ttot -= damping * np.abs(ttot) * np.sign(ang + 0.5 * dt * ttot / inertia)
        vel += dt * ftot / mass
        ang += dt * ttot / inertia
        pos += dt * vel
    out["itf"] = itf
    return out
