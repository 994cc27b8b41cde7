# ruff: noqa: F821  (YADE injects its names: O, utils, FrictMat, ...)
# Run by `yade -n -x -jN yade_side.py scene.json out.npz mode steps warmup`.
# Builds the YADE scene from the same JSON description as geosim (see scene.py).
import json
import sys
import time

import numpy as np

args = sys.argv[1:]
scene = json.load(open(args[0]))
out, mode, steps, warm = args[1], args[2], int(args[3]), int(args[4])
rolling = scene["rolling"]
if rolling:
    mat = CohFrictMat(young=scene["young"], poisson=scene["stiffness_ratio"],
                      frictionAngle=np.radians(scene["friction_deg"]), density=scene["density"],
                      isCohesive=False, momentRotationLaw=True, alphaKr=scene["rolling_stiffness"],
                      alphaKtw=0.0, etaRoll=scene["rolling_plastic"], etaTwist=-1.0)
else:
    mat = FrictMat(young=scene["young"], poisson=scene["stiffness_ratio"],
                   frictionAngle=np.radians(scene["friction_deg"]), density=scene["density"])
O.materials.append(mat)
side_x, side_y = scene.get("side_x", scene["side"]), scene.get("side_y", scene["side"])
if rolling:
    lo = Vector3(0, 0, 0)
    hi = Vector3(side_x, side_y, scene["height"])
    O.bodies.append(geom.facetBox((hi + lo) / 2, (hi - lo) / 2, wallMask=31, material=mat))
else:
    for ax, p in ((0, 0.0), (0, side_x), (1, 0.0), (1, side_y), (2, 0.0)):
        O.bodies.append(utils.wall(p, axis=ax, sense=0, material=mat))
pos = scene["pos"]
rad = scene["radius"]
ids = O.bodies.append([utils.sphere(p, r, material=mat) for p, r in zip(pos, rad, strict=True)])
if rolling:
    ig = [Ig2_Sphere_Sphere_ScGeom6D(), Ig2_Facet_Sphere_ScGeom6D()]
    ip = [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys()]
    law = [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(always_use_moment_law=True,
                                                      useIncrementalForm=True)]
    bo = [Bo1_Sphere_Aabb(), Bo1_Facet_Aabb()]
else:
    ig = [Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()]
    ip = [Ip2_FrictMat_FrictMat_FrictPhys()]
    law = [Law2_ScGeom_FrictPhys_CundallStrack()]
    bo = [Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]
O.engines = [ForceResetter(), InsertionSortCollider(bo, verletDist=scene["skin"]),
             InteractionLoop(ig, ip, law),
             NewtonIntegrator(damping=scene["damping"], gravity=scene["gravity"])]
O.dt = scene["dt"]
if warm > 0:
    O.run(warm, True)
t0 = time.perf_counter()
O.run(steps, True)
wall = time.perf_counter() - t0
P = np.array([O.bodies[i].state.pos for i in ids])
V = np.array([O.bodies[i].state.vel for i in ids])
n_int = sum(1 for i in O.interactions if i.isReal)
np.savez(out, pos=P, vel=V, radius=np.array(rad), wall=wall, steps=steps,
         unbalanced=utils.unbalancedForce(), n_interactions=n_int,
         threads=O.numThreads)
print("YADE done", wall, steps, utils.unbalancedForce())
