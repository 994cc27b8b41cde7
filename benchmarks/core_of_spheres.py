"""``geosim run`` with the DE section's core filled with spheres, not finite elements.

    python benchmarks/core_of_spheres.py run tunnel_quick -o OUT --set ...

A patch over the shipped behaviour, for one comparison: the zone is packed over its whole
box (the tunnel's circle not cut out), the core elements of the DE section above the axis
are off from the start, facets are added on the faces of the active elements round that
space (the lower core's top faces, the neighbouring sections' core ends), and at
``excavate`` the spheres crossing the tunnel's circle (centre within R + r of the axis) are
removed before the wall follows its neighbours. So the core settles with the zone during
``initial``, as the paper's 'soil elements (both FE and DE) inside the tunnel' suggests,
instead of the zone settling onto a still FE core. Used for "Above the crown, locally" in
docs/validation.md; not geosim's model (see there why).
"""

import dataclasses, sys
import numpy as np
import geosim.packing.commands as pc
import geosim.stages.coupled as cp
import geosim.stages.tunnel as tn
import geosim.interface as gi

_region_of = pc.region_of
def region_full(scene):
    r = _region_of(scene)
    return dataclasses.replace(r, tunnel_radius=0.0)
pc.region_of = region_full

STATE = {}
_ffm = gi.facets_from_mesh
def ffm(mesh, face_sets=(), shell_sets=(), **kw):
    f = _ffm(mesh, face_sets=face_sets, shell_sets=shell_sets, **kw)
    q0, lower = STATE["floor_q0"], STATE["floor_owner"]
    sel = (f.facet_quad >= q0) & (f.facet_quad < q0 + len(lower))
    f.facet_owner[sel] = lower[f.facet_quad[sel] - q0]
    STATE["floor_facets"] = sel
    return f
gi.facets_from_mesh = ffm

_attach = cp.attach_de
def attach(tm, cache_dir=None):
    sc, mesh, model = tm.scene, tm.mesh, tm.fe.model
    z = sc.de_zone; zc = -sc.tunnel.axis_depth
    cen = mesh.nodes[mesh.hex8].mean(axis=1)
    core = np.zeros(len(mesh.hex8), bool); core[tm.core] = True
    iny = (cen[:, 1] > z.y[0]) & (cen[:, 1] < z.y[1])
    upper = core & iny & (cen[:, 2] > zc)
    lower = core & iny & (cen[:, 2] < zc)
    model.hex_active[upper] = False
    local = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [0, 4, 7, 3], [1, 2, 6, 5]])
    faces = {}
    for h in range(len(mesh.hex8)):
        for lf in local:
            faces.setdefault(tuple(sorted(mesh.hex8[h, lf])), []).append((h, lf))
    quads, owners = [], []
    for h in np.flatnonzero(upper):
        for lf in local:
            q = mesh.hex8[h, lf]
            others = [o for o, _ in faces[tuple(sorted(q))] if o != h]
            if not others or upper[others[0]]:
                continue
            o = others[0]
            p = mesh.nodes[q]
            n = np.cross(p[1] - p[0], p[2] - p[0])
            into = cen[h] - p.mean(axis=0)
            quads.append(q if n @ into > 0 else q[::-1]); owners.append(o)
    db = mesh.face_sets["de_boundary"]
    STATE["floor_q0"] = len(db)
    STATE["floor_owner"] = np.array(owners)
    mesh.face_sets["de_boundary"] = np.vstack([db, np.array(quads)])
    print(f"core spheres: {int(upper.sum())} upper core hexes off, {len(quads)} quads on the active elements round them", file=sys.stderr)
    part = _attach(tm, cache_dir)
    part.core_facets[STATE["floor_facets"]] = False
    cp.set_facets(tm, part, keep_core=False)
    return part
cp.attach_de = attach

_excavate = tn.stage_excavate
def excavate(tm, stage, progress=None, resume=None, keep=None):
    if resume is None:
        s = tm.de.solver.state
        zc = -tm.scene.tunnel.axis_depth; R = tm.scene.tunnel.diameter / 2
        rho = np.hypot(s.pos[:, 0], s.pos[:, 2] - zc)
        idx = np.flatnonzero(s.active & (rho < R + s.radius))
        tm.de.solver.deactivate(idx); tm.de.interface.invalidate()
        print(f"core spheres: removed {len(idx)} spheres crossing the tunnel", file=sys.stderr)
    return _excavate(tm, stage, progress, resume, keep)
tn.stage_excavate = excavate

from geosim.cli import main
if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
