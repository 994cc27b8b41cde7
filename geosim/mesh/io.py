"""Writing meshes for ParaView, pyvista and meshio (VTU), atomically."""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from geosim.errors import GeosimError
from geosim.mesh.arrays import Mesh


@contextmanager
def atomic_path(path: str | Path, suffix: str | None = None):
    """Yield a temporary file name beside ``path``; rename it to ``path`` on success only.

    A crash or an exception leaves either the previous complete file or none.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or path.suffix,
                               dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def mesh_blocks(mesh: Mesh) -> tuple[list, list[str], list[np.ndarray]]:
    """Cell blocks of a mesh: solids by cell set, shells by shell set, faces by face set.

    Returns meshio cell blocks, the group name of each block and its ids.
    """
    blocks, names = [], []
    covered = np.zeros(len(mesh.hex8), bool)
    for name, idx in mesh.cell_sets.items():
        if len(idx) and not covered[idx].all():
            blocks.append(("hexahedron", mesh.hex8[idx]))
            names.append(name)
            covered[idx] = True
    if (~covered).any() and len(mesh.hex8):
        blocks.append(("hexahedron", mesh.hex8[~covered]))
        names.append("solid")
    for name, idx in mesh.shell_sets.items():
        blocks.append(("quad", mesh.quad4[idx]))
        names.append(name)
    for name, faces in mesh.face_sets.items():
        if len(faces):
            blocks.append(("quad", faces))
            names.append(name)
    return blocks, names, list(range(len(names)))


def write_vtu(mesh: Mesh, path: str | Path) -> Path:
    """Write the mesh as VTU with one cell block per named group.

    Cell data: ``group`` (the block's index in the order of ``mesh_blocks``) and one 0/1
    array per group name (``soil``, ``tunnel_core``, ``lining``, ...), so that ParaView's
    threshold filter or pyvista's ``threshold`` picks a group by its name.
    """
    import meshio

    blocks, names, ids = mesh_blocks(mesh)
    if not blocks:
        raise GeosimError("the mesh has no cells to write")
    cell_data = {"group": [np.full(len(c), i, dtype=np.int32) for (_, c), i in zip(blocks, ids,
                                                                                  strict=True)]}
    for i, name in enumerate(names):
        cell_data[name] = [np.full(len(c), int(j == i), dtype=np.uint8)
                           for j, (_, c) in enumerate(blocks)]
    out = meshio.Mesh(mesh.nodes, blocks, cell_data=cell_data)
    path = Path(path)
    with atomic_path(path) as tmp:
        meshio.write(tmp, out, file_format="vtu")
    return path
