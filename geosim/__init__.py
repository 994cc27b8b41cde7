"""geosim: coupled finite-discrete element analysis of soil-structure interaction around tunnels.

Coordinates throughout: z up, ground surface at z = 0, tunnel axis along y; SI units.
"""

import os as _os

# Numba's TBB threading layer (picked when a system libtbb is present) was measured to stall
# for minutes at interpreter exit after many parallel kernel calls on this project's
# machines; the workqueue layer does not, and was the fastest here. Users can still choose
# with NUMBA_THREADING_LAYER.
_os.environ.setdefault("NUMBA_THREADING_LAYER", "workqueue")

__version__ = "0.1.0"

__all__ = ["__version__"]
