"""Discrete-element packings: the initial sample, the flipping algorithm (Dang & Meguid
2010), graded tunnel zones, relaxation, packing files and the triaxial calibration.

Public API
----------
sample    : :class:`SampleSpec`, :func:`make_sample`, :class:`Sample`
flip      : :class:`Packing`, :func:`mirror_block`, :func:`tile`, :func:`block_box`,
            :func:`trim_box`, :func:`flip_box`
seams     : :func:`seam_spheres` (the holes of the sample's wall layers, filled before
            flipping; :meth:`Sample.flip_set`)
zones     : :func:`region_of`, :func:`zone_classes`, :func:`fill_region`
relax     : :func:`relax`, :func:`max_overlap`, :func:`coordination`, :func:`box_porosity`
io        : :func:`write_packing`, :func:`read_packing`, :func:`cached`, :func:`cache_key`
triaxial  : :func:`run_triaxial`, :func:`mohr_coulomb_curve`
commands  : :func:`pack_command`, :func:`calibrate_command`, :func:`build_zone`
"""

from geosim.packing.commands import build_zone, calibrate_command, pack_command
from geosim.packing.flip import Packing, block_box, flip_box, mirror_block, tile, trim_box
from geosim.packing.io import cache_key, cached, read_packing, write_packing
from geosim.packing.relax import box_porosity, coordination, max_overlap, relax
from geosim.packing.sample import Sample, SampleSpec, make_sample
from geosim.packing.seams import seam_spheres
from geosim.packing.triaxial import mohr_coulomb_curve, run_triaxial
from geosim.packing.zones import fill_region, region_of, zone_classes

__all__ = [
    "Packing", "Sample", "SampleSpec", "block_box", "box_porosity", "build_zone", "cache_key",
    "cached", "calibrate_command", "coordination", "fill_region", "flip_box",
    "make_sample", "max_overlap", "mirror_block", "mohr_coulomb_curve", "pack_command",
    "read_packing", "region_of", "relax", "run_triaxial", "seam_spheres", "tile", "trim_box",
    "write_packing", "zone_classes",
]
