"""``geosim run`` with the soil in a box given other Mohr-Coulomb values: a 'weak window'.

    WEAK_BOX='-3,3,9,11,-10,0' WEAK='24,0' \
        python benchmarks/weak_window.py run tunnel_quick --set de_zone.enabled=false ...
    WEAK_BOX='-12,12,7.75,12.25,-10,0' WEAK='30,30,48e6,0.47' \
        python benchmarks/weak_window.py run tunnel_void --set de_zone.enabled=false ...

The soil elements whose centroids lie in the box (x0,x1,y0,y1,z0,z1, m) take friction and
dilatancy angles WEAK (degrees, 'phi,psi'), and with 'phi,psi,E,nu' also Young's modulus
(Pa) and Poisson's ratio (a 'soft window': the zone's stiffness in a triaxial test);
everything else is the scene's. WEAK_K0 (optional) sets the box's initial sigma_h / sigma_v
in place of the stage's K0, as the settled spheres have their own (de_k of `initial`). Run FE-only with
the DE zone's box, this asks which continuum the coupled run's granular zone acts as: if a
window of some (phi, psi) gives the coupled run's lining forces, the coupling hands the
lining what that ground would, and the gap to the FE-only run is the zone's strength.
Used for the equivalent-ground comparison in docs/validation.md.
"""

import dataclasses
import os
import sys

import numpy as np

import geosim.fem.model as fm

box = np.array([float(v) for v in os.environ["WEAK_BOX"].split(",")]).reshape(3, 2)
weak = [float(v) for v in os.environ["WEAK"].split(",")]
if len(weak) not in (2, 4):
    raise SystemExit(f"WEAK must be 'phi,psi' or 'phi,psi,E,nu', got {os.environ['WEAK']!r}")
phi, psi = weak[:2]
stiff = {"E": weak[2], "nu": weak[3]} if len(weak) == 4 else {}
_build_model = fm.build_model


def _weak_build_model(mesh, materials, hex_material=0, *args, **kwargs):
    centroid = mesh.nodes[mesh.hex8].mean(axis=1)
    inside = np.all((centroid >= box[:, 0]) & (centroid <= box[:, 1]), axis=1)
    ids = np.broadcast_to(np.asarray(hex_material), (len(mesh.hex8),)).copy()
    soil = materials[int(ids[0])]
    materials = list(materials) + [dataclasses.replace(soil, phi=phi, psi=psi, **stiff)]
    ids[inside] = len(materials) - 1
    print(f"weak window: {int(inside.sum())} of {len(ids)} soil elements at phi {phi}, "
          f"psi {psi}" + (f", E {stiff['E']:.4g} Pa, nu {stiff['nu']:g}" if stiff else ""),
          file=sys.stderr)
    return _build_model(mesh, materials, ids, *args, **kwargs)


fm.build_model = _weak_build_model

if os.environ.get("WEAK_K0"):
    k_box = float(os.environ["WEAK_K0"])
    _geostatic = fm.geostatic_stress

    def _box_geostatic(model, K0, *args, **kwargs):
        out = _geostatic(model, K0, *args, **kwargs)
        inside = model.hex.mat == model.hex.mat.max()  # the window's material, added last
        out[inside, 0] = out[inside, 1] = k_box * out[inside, 2]
        return out

    fm.geostatic_stress = _box_geostatic

from geosim.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
