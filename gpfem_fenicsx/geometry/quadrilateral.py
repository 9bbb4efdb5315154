"""Convex quadrilateral: a structured triangulation of the unit square mapped bilinearly."""

from __future__ import annotations

import math

from gpfem_fenicsx.compat import MPI, dolfinx

import numpy as np

_SIDES = ("bottom", "right", "top", "left")


def quadrilateral_mesh(geometry, mesh_spec, comm=MPI.COMM_WORLD):
    """Map an n x n unit-square mesh onto the quadrilateral; tag the four sides by name.

    n = mesh.divisions, or the longest side over mesh.size.
    """
    n = mesh_spec.divisions or max(1, math.ceil(geometry.characteristic_length / mesh_spec.size))
    diagonal = {"right": dolfinx.mesh.DiagonalType.right, "left": dolfinx.mesh.DiagonalType.left,
                "crossed": dolfinx.mesh.DiagonalType.crossed}[mesh_spec.diagonal]  # fmt: skip
    msh = dolfinx.mesh.create_unit_square(
        comm, n, n, dolfinx.mesh.CellType.triangle, diagonal=diagonal
    )
    fdim = msh.topology.dim - 1
    msh.topology.create_connectivity(fdim, msh.topology.dim)
    tol = 1e-10
    markers = {
        "bottom": lambda x: np.isclose(x[1], 0.0, atol=tol),
        "right": lambda x: np.isclose(x[0], 1.0, atol=tol),
        "top": lambda x: np.isclose(x[1], 1.0, atol=tol),
        "left": lambda x: np.isclose(x[0], 0.0, atol=tol),
    }
    facets, values = [], []
    for tag, side in enumerate(_SIDES, start=1):
        found = dolfinx.mesh.locate_entities_boundary(msh, fdim, markers[side])
        facets.append(found)
        values.append(np.full(found.size, tag, dtype=np.int32))
    facets, first = np.unique(np.concatenate(facets), return_index=True)
    tags = dolfinx.mesh.meshtags(msh, fdim, facets.astype(np.int32), np.concatenate(values)[first])
    # bilinear map (s, r) -> sum_i N_i(s, r) X_i, corners counter-clockwise from (0, 0)
    (x1, y1), (x2, y2), (x3, y3), (x4, y4) = geometry.points
    s, r = msh.geometry.x[:, 0].copy(), msh.geometry.x[:, 1].copy()
    N = [(1 - s) * (1 - r), s * (1 - r), s * r, (1 - s) * r]
    msh.geometry.x[:, 0] = N[0] * x1 + N[1] * x2 + N[2] * x3 + N[3] * x4
    msh.geometry.x[:, 1] = N[0] * y1 + N[1] * y2 + N[2] * y3 + N[3] * y4
    return msh, tags, {side: i for i, side in enumerate(_SIDES, start=1)}
