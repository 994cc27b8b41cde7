"""The validation structures of the paper's section 4: a sphere on a beam, or on a plate.

``beam``: clamped at both end faces, uniform pressure on the top face, the sphere on the
top face's facets (hex8 faces split into four triangles, eq. 29). ``plate``: simply
supported edges (transverse displacement fixed, rotations free), uniform pressure, the
sphere on the shells' facets. The sphere carries the scene's weight as m·g (m = W/g).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geosim.errors import ConfigError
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


def _sphere(scene, gravity: float, damping: float | None):
    from geosim.dem.solver import DESolver
    from geosim.dem.state import make_materials, make_state

    sp = scene.sphere
    if gravity <= 0:
        raise ConfigError("must be > 0 for a weighted sphere", "solver.gravity", gravity)
    mass = sp.weight / gravity
    density = mass / (4.0 / 3.0 * np.pi * sp.radius**3)
    p, itf = sp.particles, sp.interface
    cundall = p.damping if damping is None else damping
    mats = make_materials(young=[p.kn, itf.kn], stiffness_ratio=[p.ks_kn, itf.ks_kn],
                          friction_deg=[p.friction, itf.friction], density=[density, density],
                          damping=[cundall, cundall],
                          rolling_stiffness=[p.rolling_stiffness, itf.rolling_stiffness],
                          rolling_plastic=[p.rolling_plastic, itf.rolling_plastic])
    state = make_state(np.array([sp.position], float), np.array([sp.radius]), mats, material=0,
                       shape_factor=p.shape_factor)
    return DESolver(state, mats, gravity=(0.0, 0.0, -gravity), skin=0.5 * sp.radius)


def build_structure(scene: BeamScene | PlateScene, damping: float | None = None) -> StructureRun:
    """FE model, sphere and facets of a beam or plate scene, joined in one loop."""
    from geosim.interface import Interface, facets_from_mesh
    from geosim.mesh.build import build_mesh

    mesh = build_mesh(scene)
    fe = _fe(scene, mesh)
    if scene.sphere is None:
        return StructureRun(CoupledLoop(fe=fe, safety=scene.solver.safety), mesh)
    de = _sphere(scene, scene.solver.gravity, damping)
    if isinstance(scene, BeamScene):
        facets = facets_from_mesh(mesh, face_sets=("top",), material=1)
    else:
        facets = facets_from_mesh(mesh, shell_sets=("plate",), material=1)
    itf = Interface(facets, skin=0.5 * scene.sphere.radius,
                    with_rolling=bool(scene.sphere.particles.rolling_stiffness > 0))
    loop = CoupledLoop(fe=fe, de=de, interface=itf, facet_material=1,
                       safety=scene.solver.safety, dt=scene.solver.time_step)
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
