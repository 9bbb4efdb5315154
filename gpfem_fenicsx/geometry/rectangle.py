"""Rectangle [x0, x0 + width] x [y0, y0 + height], structured (dolfinx) or gmsh."""

from __future__ import annotations

import math

from gpfem_fenicsx.compat import MPI, dolfinx

import numpy as np

from .gmsh_bridge import gmsh_model_to_mesh

_SIDES = ("left", "right", "bottom", "top")


def _tag_sides(msh, geometry) -> tuple:
    x0, y0 = geometry.x0, geometry.y0
    x1, y1 = x0 + geometry.width, y0 + geometry.height
    tol = 1e-9 * max(geometry.width, geometry.height)
    markers = {
        "left": lambda x: np.isclose(x[0], x0, atol=tol),
        "right": lambda x: np.isclose(x[0], x1, atol=tol),
        "bottom": lambda x: np.isclose(x[1], y0, atol=tol),
        "top": lambda x: np.isclose(x[1], y1, atol=tol),
    }
    fdim = msh.topology.dim - 1
    msh.topology.create_connectivity(fdim, msh.topology.dim)
    facets, values = [], []
    for tag, side in enumerate(_SIDES, start=1):
        found = dolfinx.mesh.locate_entities_boundary(msh, fdim, markers[side])
        facets.append(found)
        values.append(np.full(found.size, tag, dtype=np.int32))
    facets = np.concatenate(facets)
    values = np.concatenate(values)
    # a corner facet cannot belong to two sides; keep the first tag of duplicates
    facets, first = np.unique(facets, return_index=True)
    tags = dolfinx.mesh.meshtags(msh, fdim, facets.astype(np.int32), values[first])
    return tags, {side: i for i, side in enumerate(_SIDES, start=1)}


def rectangle_mesh(geometry, mesh_spec, comm=MPI.COMM_WORLD):
    """Triangulate the rectangle with P1 triangles of size about ``mesh_spec.size``."""
    nx = max(1, math.ceil(geometry.width / mesh_spec.size - 1e-9))
    ny = max(1, math.ceil(geometry.height / mesh_spec.size - 1e-9))
    if mesh_spec.generator == "structured":
        diagonal = {
            "right": dolfinx.mesh.DiagonalType.right,
            "left": dolfinx.mesh.DiagonalType.left,
            "crossed": dolfinx.mesh.DiagonalType.crossed,
        }[mesh_spec.diagonal]
        corners = [
            np.array([geometry.x0, geometry.y0]),
            np.array([geometry.x0 + geometry.width, geometry.y0 + geometry.height]),
        ]
        msh = dolfinx.mesh.create_rectangle(
            comm, corners, [nx, ny], dolfinx.mesh.CellType.triangle, diagonal=diagonal
        )
    else:
        msh = gmsh_model_to_mesh(_gmsh_rectangle(geometry, mesh_spec.size), comm)
    tags, ids = _tag_sides(msh, geometry)
    return msh, tags, ids


def _gmsh_rectangle(geometry, size):
    def build(gmsh):
        gmsh.model.occ.addRectangle(geometry.x0, geometry.y0, 0.0, geometry.width, geometry.height)
        gmsh.model.occ.synchronize()
        gmsh.model.addPhysicalGroup(2, [1], 1)
        gmsh.option.setNumber("Mesh.MeshSizeMin", size)
        gmsh.option.setNumber("Mesh.MeshSizeMax", size)
        gmsh.option.setNumber("Mesh.Algorithm", 6)

    return build
