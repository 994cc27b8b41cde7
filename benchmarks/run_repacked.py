"""``geosim`` with the DE zone packed under other parameters than the run's.

    PACK_SCENE=tunnel_quick PACK_SETS='de_zone.seed=7;...' \
        python benchmarks/run_repacked.py run tunnel_quick --set de_zone.particles.kn=4.3e9 ...

The packing (and its cache entry) is that of PACK_SCENE with the ``;``-separated PACK_SETS
overrides (default: the built-in tunnel_quick as shipped); the stages run with the scene and
``--set`` values on the command line. So one packing can be run under several contact laws
(a packing's cache key holds the law it was compacted with, and a stiffer law would pack
another structure). Used for the calibrated-law comparison in docs/validation.md.
"""

import os
import sys

import geosim.packing.commands as pc
from geosim.scene.load import load_scene

pack_sets = [s for s in os.environ.get("PACK_SETS", "").split(";") if s]
pack_scene = load_scene(os.environ.get("PACK_SCENE", "tunnel_quick"), pack_sets)
_zone_parameters, _build_zone = pc.zone_parameters, pc.build_zone
pc.zone_parameters = lambda scene, *a, **k: _zone_parameters(pack_scene, *a, **k)
pc.build_zone = lambda scene, *a, **k: _build_zone(pack_scene, *a, **k)

from geosim.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
