"""The validation structures of the paper's section 4: a sphere on a beam, or on a plate.

``beam``: clamped at both end faces, uniform pressure on the top face, the sphere on the
top face's facets (hex8 faces split into four triangles, eq. 29). ``plate``: simply
supported edges (transverse displacement fixed, rotations free), uniform pressure, the
sphere on the shells' facets. The sphere carries the scene's weight as m·g (m = W/g).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geosim.scene.model import BeamScene, PlateScene
from geosim.solver.loop import CoupledLoop, FEPart, StageResult


@dataclass
class StructureRun:
    loop: CoupledLoop
    mesh: object
    result: StageResult | None = None


def _fe(scene, mesh):
    from geosim.fem.bc import BoundaryConditions
    from geosim.fem.materials import Material
    from geosim.fem.model import build_model, new_state

    geom = scene.beam if isinstance(scene, BeamScene) else scene.plate
    mat = scene.materials[geom.material]
    fm = Material(E=mat.young, nu=mat.poisson, rho=mat.density)
    integration = "one_point" if scene.solver.integration == "reduced" else "full"
    if isinstance(scene, BeamScene):
        model = build_model(mesh, [fm], integration=integration)
        bc = BoundaryConditions.empty(model).fix("end_xmin").fix("end_xmax")
        pressure = scene.stages[0].pressure
        if pressure:
            bc = bc.pressure("top", pressure)
    else:
        model = build_model(mesh, [fm], shell_thickness=scene.plate.thickness)
        bc = BoundaryConditions.empty(model).fix("boundary", "z")
        # In-plane rigid-body modes: pin one corner, roller another.
        corner = int(np.flatnonzero((np.abs(mesh.nodes[:, 0]) < 1e-9)
                                    & (np.abs(mesh.nodes[:, 1]) < 1e-9))[0])
        bc = bc.fix(np.array([corner]), "xy")
        other = int(np.flatnonzero((np.abs(mesh.nodes[:, 0] - scene.plate.size[0]) < 1e-9)
                                   & (np.abs(mesh.nodes[:, 1]) < 1e-9))[0])
        bc = bc.fix(np.array([other]), "y")
        pressure = scene.stages[0].pressure
        if pressure:
            bc = bc.pressure(mesh.quad4, pressure)  # shell normals +z: the load acts down
    return FEPart(model, new_state(model), bc)


def _sphere(scene, damping: float | None):
    """The sphere: inertia from the scene density, its weight a fictitious body force.

    The paper (section 4.1) assigns the 0.1 m sphere "a fictitious weight of 9810 N"; its
    density is Table I's 2600 kg/m^3, so its mass is m = rho (4/3) pi R^3 = 1.36 kg and the
    weight W acts as the body force m g_W with g_W = W/m (along -z). Statics does not depend
    on the mass; dynamics does: with m = W/g = 1000 kg the rolling mode of the sphere in the
    beam's dimple, omega^2 = (5/7) (W/m) kappa (kappa the dimple curvature), is about
    sqrt(735) = 27 times slower, about 16 000 steps per period at the FE-bound step, which
    no damping coefficient can cure (see docs/validation_coupled.md).
    """
    from geosim.dem.solver import DESolver
    from geosim.dem.state import make_materials, make_state

    sp = scene.sphere
    p, itf = sp.particles, sp.interface
    cundall = p.damping if damping is None else damping
    mats = make_materials(young=[p.kn, itf.kn], stiffness_ratio=[p.ks_kn, itf.ks_kn],
                          friction_deg=[p.friction, itf.friction],
                          density=[p.density, p.density], damping=[cundall, cundall],
                          rolling_stiffness=[p.rolling_stiffness, itf.rolling_stiffness],
                          rolling_plastic=[p.rolling_plastic, itf.rolling_plastic])
    state = make_state(np.array([sp.position], float), np.array([sp.radius]), mats, material=0,
                       shape_factor=p.shape_factor)
    g_w = sp.weight / float(state.mass[0])
    return DESolver(state, mats, gravity=(0.0, 0.0, -g_w), skin=0.5 * sp.radius)


def build_structure(scene: BeamScene | PlateScene, damping: float | None = None) -> StructureRun:
    """FE model, sphere and facets of a beam or plate scene, joined in one loop."""
    from geosim.interface import Interface, facets_from_mesh
    from geosim.mesh.build import build_mesh

    mesh = build_mesh(scene)
    fe = _fe(scene, mesh)
    if scene.sphere is None:
        return StructureRun(CoupledLoop(fe=fe, safety=scene.solver.safety), mesh)
    de = _sphere(scene, damping)
    if isinstance(scene, BeamScene):
        facets = facets_from_mesh(mesh, face_sets=("top",), material=1)
    else:
        facets = facets_from_mesh(mesh, shell_sets=("plate",), material=1)
    itf = Interface(facets, skin=0.5 * scene.sphere.radius,
                    with_rolling=bool(scene.sphere.particles.rolling_stiffness > 0))
    fixed = None
    if isinstance(scene, BeamScene) and abs(scene.sphere.position[1]) < 1e-12:
        # On the beam's centre line the sphere's lateral equilibrium is unstable: a lateral
        # offset e twists the beam by about W e L/(4 G J), tilting the top face towards
        # the sphere (a negative lateral stiffness of order W^2 L/(2 G J)); from round-off
        # the sphere leaves the beam sideways within a few thousand steps. The paper's
        # problem is symmetric about y = 0, so the sphere is held in that plane: y and the
        # spins about x and z stay zero (docs/validation_coupled.md).
        fixed = np.zeros((1, 6), bool)
        fixed[0, [1, 3, 5]] = True
    loop = CoupledLoop(fe=fe, de=de, interface=itf, facet_material=1,
                       safety=scene.solver.safety, dt=scene.solver.time_step,
                       sphere_fixed=fixed)
    return StructureRun(loop, mesh)


def run_structure(scene: BeamScene | PlateScene, damping: float | None = None,
                  progress=None) -> StructureRun:
    """Build and run the single load stage of a beam or plate scene to equilibrium."""
    run = build_structure(scene, damping)
    stage = scene.stages[0]
    max_steps = stage.max_steps or scene.solver.max_steps
    run.result = run.loop.run(scene.solver.force_tolerance, scene.solver.energy_tolerance,
                              max_steps, progress=progress)
    return run


# ------------------------------------------------------------------ references (section 4)
def timoshenko_clamped_point(L: float, b: float, h: float, E: float, nu: float,
                             P: float) -> float:
    """Midspan deflection of a clamped-clamped beam under a midspan point load P (N).

    ``w = P L^3 / (192 E I) + P L / (4 kappa G A)`` (bending plus Timoshenko shear),
    ``kappa = 10 (1 + nu)/(12 + 11 nu)`` (Cowper 1966, rectangle), ``I = b h^3/12``,
    ``A = b h``, ``G = E/(2 (1 + nu))``. The counterpart of
    :func:`geosim.fem.cases.timoshenko_clamped_udl`; the paper's section 4.1 compares the
    sum of the two with its coupled result (0.323 against 0.325 m for its geometry).
    """
    I = b * h**3 / 12.0
    G = E / (2.0 * (1.0 + nu))
    kappa = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu)
    return P * L**3 / (192.0 * E * I) + P * L / (4.0 * kappa * G * b * h)


def navier_plate_point_centre(a: float, t: float, E: float, nu: float, P: float,
                              terms: int = 401) -> float:
    """Centre deflection of a simply supported square Kirchhoff plate, central load P (N).

    Navier's double series (Timoshenko & Woinowsky-Krieger, section 34):
    ``w = 4 P a^2/(pi^4 D) sum_{m,n odd} 1/(m^2 + n^2)^2``, ``D = E t^3/(12 (1 - nu^2))``;
    the coefficient is 0.01160 P a^2/D. ``terms`` odd indices per direction (the tail is
    below 1e-6 relative at the default).
    """
    D = E * t**3 / (12.0 * (1.0 - nu**2))
    k = np.arange(1, 2 * terms, 2, dtype=float)
    s = 1.0 / (k[:, None] ** 2 + k[None, :] ** 2) ** 2
    return 4.0 * P * a**2 / (np.pi**4 * D) * float(s.sum())


def centre_deflection(run: StructureRun) -> float:
    """Deflection (m, positive down) at the structure's centre.

    Beam: mean -u_z of the midspan cross-section's nodes (as ``geosim.fem.cases.run_beam``).
    Plate: -u_z of the node nearest the centre.
    """
    x = run.mesh.nodes
    u = run.loop.fe.state.u
    if run.mesh.hex8 is not None and len(run.mesh.hex8):
        xm = 0.5 * (x[:, 0].min() + x[:, 0].max())
        mid = np.abs(x[:, 0] - xm) < 1e-9 * (x[:, 0].max() - x[:, 0].min())
        return -float(u[mid, 2].mean())
    c = 0.5 * (x[:, :2].min(axis=0) + x[:, :2].max(axis=0))
    i = int(np.argmin(np.linalg.norm(x[:, :2] - c, axis=1)))
    return -float(u[i, 2])


def equivalent_fe(scene: BeamScene | PlateScene, point: np.ndarray, tol: float = 1e-8
                  ) -> StructureRun:
    """The FE structure alone under the scene's pressure plus the sphere's weight as a
    nodal point load at the top-surface node nearest ``point`` (fictitious-mass relaxation).

    The discrete counterpart of the coupled result: it carries the mesh's own error
    against the closed forms, so the difference between the two isolates what the sphere,
    the facets and the coupled loop add.
    """
    from geosim.fem.relaxation import solve
    from geosim.mesh.build import build_mesh

    mesh = build_mesh(scene)
    fe = _fe(scene, mesh)
    x = mesh.nodes
    top = x[:, 2] >= x[:, 2].max() - 1e-9
    cand = np.flatnonzero(top)
    node = int(cand[np.argmin(np.linalg.norm(x[cand, :2] - np.asarray(point)[:2], axis=1))])
    fe.bc.f_ext[node, 2] -= scene.sphere.weight
    res = solve(fe.model, fe.state, fe.bc, tol=tol, tol_ke=1e-12, max_steps=400_000)
    loop = CoupledLoop(fe=fe, safety=scene.solver.safety)
    out = StructureRun(loop, mesh)
    out.result = res
    return out
