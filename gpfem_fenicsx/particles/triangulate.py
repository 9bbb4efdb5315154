"""Constrained Delaunay triangulation of a node cloud inside its boundary (gmsh, rank 0).

``gmsh.algorithm.triangulate`` keeps every input point (no Steiner points) and every
constrained edge, but fills the convex hull.  The triangles outside the domain are removed by
a flood fill: triangles connected across unconstrained edges form components; a component is
inside when its triangles lie on the left of the oriented boundary edges they touch (the
boundary is oriented counter-clockwise around the domain).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .geometry import (
    boundary_edges,
    directed_side_lookup,
    orient_counter_clockwise,
    unique_edges,
)


class TriangulationError(RuntimeError):
    """The cloud and its boundary do not give a valid triangulation (folded boundary).

    ``edge``: the (a, b) boundary edge that could not be recovered, if that was the failure.
    """

    def __init__(self, message: str, edge: tuple[int, int] | None = None):
        super().__init__(message)
        self.edge = edge


def _gmsh_triangulate(points: np.ndarray, edges: np.ndarray) -> np.ndarray:
    import gmsh

    initialised = gmsh.isInitialized()
    if not initialised:
        gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    try:
        flat = np.ascontiguousarray(points[:, :2], dtype=np.float64).ravel()
        constrained = (np.asarray(edges, dtype=np.int64) + 1).ravel().tolist()
        tri = gmsh.algorithm.triangulate(flat, constrained)
    finally:
        if not initialised:
            gmsh.finalize()
    return np.asarray(tri, dtype=np.int64).reshape(-1, 3) - 1


def constrained_triangulation(points: np.ndarray, boundary: np.ndarray) -> np.ndarray:
    """Counter-clockwise cells of the Delaunay triangulation of ``points`` inside ``boundary``.

    Args:
        points: (n, 2) node coordinates.
        boundary: (k, 2) oriented boundary edges (domain on the left), closed loops.

    Raises:
        TriangulationError: a boundary edge is missing from the triangulation (the boundary
            crosses itself) or a boundary edge has no interior triangle.
    """
    cells = orient_counter_clockwise(points, _gmsh_triangulate(points, boundary))
    edges, side_edge = unique_edges(cells)
    # which unique edges are constrained, and the orientation each boundary edge requires
    n = points.shape[0]
    keys = edges[:, 0] * n + edges[:, 1]  # sorted (np.unique output)
    wanted = np.minimum(boundary[:, 0], boundary[:, 1]) * n + np.maximum(
        boundary[:, 0], boundary[:, 1]
    )
    pos = np.clip(np.searchsorted(keys, wanted), 0, keys.size - 1)
    if np.any(keys[pos] != wanted):
        a, b = boundary[np.flatnonzero(keys[pos] != wanted)[0]]
        pa, pb = points[a], points[b]
        raise TriangulationError(
            f"boundary edge ({a}, {b}) from ({pa[0]:.6g}, {pa[1]:.6g}) to ({pb[0]:.6g}, "
            f"{pb[1]:.6g}) is not in the triangulation",
            edge=(int(a), int(b)),
        )
    constrained = np.zeros(edges.shape[0], dtype=bool)
    constrained[pos] = True
    # triangles adjacent across unconstrained edges
    m = cells.shape[0]
    owner = np.repeat(np.arange(m), 3)
    flat = side_edge.ravel()
    order = np.argsort(flat, kind="stable")
    flat_sorted, owner_sorted = flat[order], owner[order]
    pair = np.flatnonzero(flat_sorted[1:] == flat_sorted[:-1])
    free = ~constrained[flat_sorted[pair]]
    a, b = owner_sorted[pair][free], owner_sorted[pair + 1][free]
    graph = coo_matrix((np.ones(a.size), (a, b)), shape=(m, m))
    ncomp, label = connected_components(graph, directed=False)
    # a cell side (v_k, v_k+1) of a ccw cell has the cell on its left: it is inside when that
    # side appears in the boundary with the same direction
    cell, _ = directed_side_lookup(cells, boundary, points.shape[0])
    reverse, _ = directed_side_lookup(cells, boundary[:, ::-1], points.shape[0])
    vote = np.bincount(label[cell[cell >= 0]], minlength=ncomp).astype(float)
    vote -= np.bincount(label[reverse[reverse >= 0]], minlength=ncomp)
    inside = vote[label] > 0
    kept = cells[inside]
    used = np.zeros(edges.shape[0], dtype=int)
    np.add.at(used, side_edge[inside].ravel(), 1)
    if np.any(used[constrained] != 1):
        raise TriangulationError("a boundary edge does not bound exactly one interior triangle")
    return kept


def _directed_keys(edges: np.ndarray, n: int) -> np.ndarray:
    return edges[:, 0].astype(np.int64) * n + edges[:, 1]


def cavity_triangulation(points: np.ndarray, kept_cells: np.ndarray,
                         boundary: np.ndarray) -> np.ndarray:  # fmt: skip
    """Triangulate the part of the domain that ``kept_cells`` leave uncovered.

    The cavity is bounded by the domain boundary edges that no kept cell has and by the kept
    region's inner edges, reversed (the cavity lies on their right).  Returns the cavity's
    counter-clockwise cells (constrained Delaunay of ``points``); an empty cavity gives none.
    """
    n = points.shape[0]
    if kept_cells.shape[0] == 0:
        return constrained_triangulation(points, boundary)
    kept_edges = boundary_edges(kept_cells)
    domain = set(_directed_keys(boundary, n).tolist())
    kept = set(_directed_keys(kept_edges, n).tolist())
    outer = boundary[~np.isin(_directed_keys(boundary, n), list(kept))]
    inner = kept_edges[~np.isin(_directed_keys(kept_edges, n), list(domain))][:, ::-1]
    cavity = np.vstack([outer, inner]) if outer.size or inner.size else np.empty((0, 2), int)
    if cavity.shape[0] == 0:
        return np.empty((0, 3), dtype=np.int64)
    return constrained_triangulation(points, np.ascontiguousarray(cavity, dtype=np.int64))
