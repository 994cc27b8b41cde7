"""Structured meshes built directly in numpy: blocks and plates for tests and kernels.

The scene meshes (tunnel, beam, plate) come from :mod:`geosim.geometry` through gmsh; these
generators give the same element types without starting gmsh, for small, fast tests.
"""

from __future__ import annotations

import numpy as np

from geosim.mesh.arrays import Mesh


def box_hex8(
    n: tuple[int, int, int],
    size: tuple[float, float, float],
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> Mesh:
    """A block of ``nx*ny*nz`` hex8 elements with the six faces as named sets.

    Face sets ``xmin, xmax, ymin, ymax, zmin, zmax`` hold outward-oriented quads; node sets of
    the same names hold the nodes on each face. The cell set ``all`` holds every element.
    """
    nx, ny, nz = n
    xs = [np.linspace(o, o + s, k + 1) for o, s, k in zip(origin, size, n, strict=True)]
    X, Y, Z = np.meshgrid(*xs, indexing="ij")
    nodes = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])

    def nid(i, j, k):
        return (i * (ny + 1) + j) * (nz + 1) + k

    i, j, k = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    i, j, k = i.ravel(), j.ravel(), k.ravel()
    hexes = np.column_stack(
        [
            nid(i, j, k), nid(i + 1, j, k), nid(i + 1, j + 1, k), nid(i, j + 1, k),
            nid(i, j, k + 1), nid(i + 1, j, k + 1), nid(i + 1, j + 1, k + 1), nid(i, j + 1, k + 1),
        ]
    )
    # Local faces of a hex8 with outward normals (gmsh/VTK order).
    local = {
        "zmin": [0, 3, 2, 1], "zmax": [4, 5, 6, 7],
        "ymin": [0, 1, 5, 4], "ymax": [2, 3, 7, 6],
        "xmin": [0, 4, 7, 3], "xmax": [1, 2, 6, 5],
    }
    sel = {
        "xmin": i == 0, "xmax": i == nx - 1,
        "ymin": j == 0, "ymax": j == ny - 1,
        "zmin": k == 0, "zmax": k == nz - 1,
    }
    face_sets = {name: hexes[sel[name]][:, local[name]] for name in local}
    node_sets = {name: np.unique(f) for name, f in face_sets.items()}
    return Mesh(
        nodes=nodes,
        hex8=hexes,
        cell_sets={"all": np.arange(len(hexes))},
        face_sets=face_sets,
        node_sets=node_sets,
    )


def rect_quad4(
    n: tuple[int, int],
    size: tuple[float, float],
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> Mesh:
    """A flat ``nx*ny`` quad4 shell mesh in the plane z = origin[2], normals along +z.

    Node sets ``xmin, xmax, ymin, ymax`` hold the edges; ``boundary`` all four; shell set
    ``all`` every element.
    """
    nx, ny = n
    xs = np.linspace(origin[0], origin[0] + size[0], nx + 1)
    ys = np.linspace(origin[1], origin[1] + size[1], ny + 1)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    nodes = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, origin[2])])

    def nid(i, j):
        return i * (ny + 1) + j

    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    i, j = i.ravel(), j.ravel()
    quads = np.column_stack([nid(i, j), nid(i + 1, j), nid(i + 1, j + 1), nid(i, j + 1)])
    ii, jj = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    node_sets = {
        "xmin": np.flatnonzero(ii == 0), "xmax": np.flatnonzero(ii == nx),
        "ymin": np.flatnonzero(jj == 0), "ymax": np.flatnonzero(jj == ny),
    }
    node_sets["boundary"] = np.unique(np.concatenate(list(node_sets.values())))
    return Mesh(nodes=nodes, quad4=quads, shell_sets={"all": np.arange(len(quads))}, node_sets=node_sets)
