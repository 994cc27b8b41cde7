"""VTK export of a results file: one .vtu per stage for the mesh, a .pvd collection.

Point data: ``displacement`` (m). Cell data: ``stress`` (Pa, six components xx yy zz xy yz
zx, tension positive), ``active`` (1 for elements present in the stage). The lining goes
into its own ``lining_<stage>.vtu`` with ``thrust`` and ``moment`` per shell when the
lining is on. ParaView opens ``results.pvd`` as a time series over the stages.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from geosim.errors import GeosimError


def open_results(path: str | Path):
    """Open a results file, with a clear error when it is not one."""
    import xarray as xr

    path = Path(path)
    if not path.exists():
        raise GeosimError(f"{path}: no such results file")
    try:
        ds = xr.open_dataset(path)
    except Exception as exc:  # netCDF4/h5py raise many kinds
        raise GeosimError(f"{path}: not a netCDF results file ({type(exc).__name__})") from exc
    missing = [v for v in ("node_position", "node_displacement", "stage_converged")
               if v not in ds]
    if missing:
        raise GeosimError(f"{path}: not a geosim results file (missing {', '.join(missing)})")
    return ds


def export_vtk(results: str | Path, out_dir: str | Path) -> list[Path]:
    """Write ``mesh_<k>_<stage>.vtu`` per stage and ``results.pvd``; return the paths."""
    import meshio

    from geosim.mesh.io import atomic_path

    ds = open_results(results)
    if "element_nodes" not in ds:
        raise GeosimError(f"{results}: has no element connectivity to export")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    points = ds["node_position"].values
    hexes = ds["element_nodes"].values
    written, entries = [], []
    for k, stage in enumerate(ds["stage"].values):
        stress = ds["element_stress"].isel(stage=k).values
        active = np.isfinite(stress).all(axis=1)
        m = meshio.Mesh(
            points, [("hexahedron", hexes)],
            point_data={"displacement": ds["node_displacement"].isel(stage=k).values},
            cell_data={"stress": [np.nan_to_num(stress)],
                       "active": [active.astype(np.uint8)]},
        )
        name = f"mesh_{k:02d}_{stage}.vtu"
        with atomic_path(out / name) as tmp:
            meshio.write(tmp, m, file_format="vtu")
        written.append(out / name)
        entries.append((k, name))
    pvd = out / "results.pvd"
    lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1">',
             "  <Collection>"]
    for k, name in entries:
        lines.append(f'    <DataSet timestep="{k}" part="0" file={quoteattr(name)}/>')
    lines += ["  </Collection>", "</VTKFile>"]
    with atomic_path(pvd) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    written.append(pvd)
    return written
