"""Gauss-point history transfer between two triangulations of a node cloud (arrays only).

Two mappings, as in G-PFEM (Monforte et al 2017):

- ``centroid``: a new Gauss point takes the value of the old Gauss point nearest to it in
  the old cell that contains it (one-point rule: the old cell's value).  O(h).
- ``least-squares``: a linear polynomial a + b (x - x_q) + c (y - y_q) is fitted by least
  squares to the old Gauss-point values of the containing cell's vertex patch; the new
  value is a.  Exact for linear fields, O(h^2) for smooth ones.

Points outside the old mesh (the boundary moved, contact) fall back to the nearest cell: the
candidate cell whose smallest barycentric coordinate is largest.  Tensors are mapped in the
log-Euclidean sense (log b^e linearly, then exp), so that b^e stays symmetric positive
definite; positive scalars (volume ratios) by their logarithm.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.spatial import cKDTree

from ..timing import timed
from .state import GAUSS_KINDS as KINDS

MAPPINGS = ("centroid", "least-squares")
#: KINDS, how a cell field is mapped: "plain" (linearly), "positive" (its log), "tensor" (the
#: log of a symmetric positive definite (11, 22, 12, 33) tensor)


def gauss_points(points: np.ndarray, cells: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(m, q, 2) physical positions of the reference Gauss points (q, 2) of every cell."""
    p0 = points[cells[:, 0]]
    d1 = points[cells[:, 1]] - p0
    d2 = points[cells[:, 2]] - p0
    xi, eta = reference[:, 0], reference[:, 1]
    return p0[:, None, :] + xi[None, :, None] * d1[:, None, :] + eta[None, :, None] * d2[:, None, :]


def locate(points: np.ndarray, cells: np.ndarray, query: np.ndarray, candidates: int = 12):
    """Cell of the old mesh containing each query point, or the nearest one.

    Returns (cell (q,), inside (q,) bool): the candidate (among the nearest cell centroids)
    whose smallest barycentric coordinate is largest; ``inside`` when that coordinate is
    >= -1e-10.
    """
    centroids = points[cells].mean(axis=1)
    k = min(candidates, cells.shape[0])
    _, near = cKDTree(centroids).query(query, k=k)
    near = near.reshape(query.shape[0], k)
    p0 = points[cells[near, 0]]
    d1 = points[cells[near, 1]] - p0
    d2 = points[cells[near, 2]] - p0
    r = query[:, None, :] - p0
    det = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
    l1 = (r[..., 0] * d2[..., 1] - r[..., 1] * d2[..., 0]) / det
    l2 = (d1[..., 0] * r[..., 1] - d1[..., 1] * r[..., 0]) / det
    lowest = np.minimum(np.minimum(l1, l2), 1.0 - l1 - l2)
    best = np.argmax(lowest, axis=1)
    rows = np.arange(query.shape[0])
    return near[rows, best], lowest[rows, best] >= -1e-10


def vertex_patches(cells: np.ndarray, num_points: int) -> csr_matrix:
    """Cell-to-cell adjacency through shared vertices (the cell itself included)."""
    m = cells.shape[0]
    incidence = csr_matrix(
        (np.ones(3 * m), (np.repeat(np.arange(m), 3), cells.ravel())), shape=(m, num_points)
    )
    return (incidence @ incidence.T).tocsr()


# ------------------------------------------------------------------ field transforms
def _sym2_log_exp(t: np.ndarray, fn) -> np.ndarray:
    """Apply fn to the eigenvalues of the 2x2 block (11, 22, 12) and to the 33 component."""
    a, d, b = t[:, 0], t[:, 1], t[:, 2]
    mean, half = 0.5 * (a + d), 0.5 * (a - d)
    radius = np.hypot(half, b)
    lam1, lam2 = mean + radius, mean - radius
    f1, f2 = fn(lam1), fn(lam2)
    # f(T) = f1 P1 + f2 P2, P1 = (T - lam2 I) / (lam1 - lam2); equal eigenvalues: f1 I
    gap = lam1 - lam2
    safe = gap > 1e-12 * np.maximum(np.abs(mean), 1e-300)
    slope = np.where(safe, (f1 - f2) / np.where(safe, gap, 1.0), 0.0)
    out = np.empty_like(t)
    out[:, 0] = np.where(safe, f2 + slope * (a - lam2), f1)
    out[:, 1] = np.where(safe, f2 + slope * (d - lam2), f1)
    out[:, 2] = slope * b
    out[:, 3] = fn(t[:, 3])
    return out


def _transform(values: np.ndarray, kind: str, fn) -> np.ndarray:
    """Apply fn (log before mapping, exp after) as the field's kind asks."""
    if kind == "tensor":
        flat = values.reshape(-1, values.shape[-1])
        return _sym2_log_exp(flat, fn).reshape(values.shape)
    if kind == "positive":
        return fn(values)
    return values


# ------------------------------------------------------------------ mappings
def _centroid_map(old_gp, old_values, cell, query):
    """Value of the old Gauss point nearest to each query point within its located cell."""
    if old_gp.shape[1] == 1:
        return old_values[cell, 0]
    d = np.linalg.norm(old_gp[cell] - query[:, None, :], axis=2)
    return old_values[cell, np.argmin(d, axis=1)]


def _least_squares_map(old_gp, old_values, cell, query, patches, scale):
    """Linear least-squares fit on the Gauss points of the located cell's vertex patch."""
    q_pts = old_gp.shape[1]
    ncomp = old_values.shape[-1]
    rows = patches[cell]
    lengths = np.diff(rows.indptr)
    width = int(lengths.max())
    pad = np.zeros((cell.size, width), dtype=np.int64)
    mask = np.arange(width)[None, :] < lengths[:, None]
    pad[mask] = rows.indices
    # every Gauss point of every patch cell
    gp = old_gp[pad].reshape(cell.size, width * q_pts, 2)
    vals = old_values[pad].reshape(cell.size, width * q_pts, ncomp)
    weight = np.repeat(mask, q_pts, axis=1).astype(float)
    h = scale[cell][:, None]
    dx = (gp[..., 0] - query[:, None, 0]) / h
    dy = (gp[..., 1] - query[:, None, 1]) / h
    basis = np.stack([np.ones_like(dx), dx, dy], axis=2) * weight[..., None]  # (q, P, 3)
    normal = np.einsum("qpi,qpj->qij", basis, basis)
    rhs = np.einsum("qpi,qpc->qic", basis, vals)
    det = np.linalg.det(normal)
    ok = det > 1e-10 * np.maximum(np.einsum("qii->q", normal), 1.0) ** 3
    out = _centroid_map(old_gp, old_values, cell, query).copy()
    if np.any(ok):
        coef = np.linalg.solve(normal[ok], rhs[ok])
        out[ok] = coef[:, 0, :]
    return out


@timed("transfer")
def transfer_cell_data(old_points, old_cells, new_points, new_cells, reference_points,
                       fields: dict, kinds: dict, mapping: str = "centroid"):  # fmt: skip
    """Map Gauss-point fields from the old to the new triangulation.

    Args:
        old_points: (n_old, 2) particles of the old triangulation.
        old_cells: (m_old, 3) its triangles.
        new_points: (n_new, 2) particles of the new triangulation.
        new_cells: (m_new, 3) its triangles.
        reference_points: (q, 2) Gauss points on the reference triangle (same rule on both).
        fields: name -> (m_old, q, ncomp) values.
        kinds: name -> one of ``KINDS`` (default "plain").
        mapping: one of ``MAPPINGS``.

    Returns:
        (name -> (m_new, q, ncomp) values, number of new Gauss points outside the old mesh).
    """
    if mapping not in MAPPINGS:
        raise ValueError(f"mapping must be one of {MAPPINGS}, got {mapping!r}")
    q = reference_points.shape[0]
    if new_cells.shape[0] == 0:  # nothing to map (a local remesh that rebuilt no cell)
        empty = {k: np.empty((0, q, np.asarray(v).shape[-1])) for k, v in fields.items()}
        return empty, 0
    old_gp = gauss_points(old_points, old_cells, reference_points)
    new_gp = gauss_points(new_points, new_cells, reference_points).reshape(-1, 2)
    cell, inside = locate(old_points, old_cells, new_gp)
    patches = scale = None
    if mapping == "least-squares":
        patches = vertex_patches(old_cells, old_points.shape[0])
        p = old_points[old_cells]
        scale = np.max(np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2), axis=1)
    out = {}
    for name, values in fields.items():
        kind = kinds.get(name, "plain")
        if kind not in KINDS:
            raise ValueError(f"kind of {name} must be one of {KINDS}, got {kind!r}")
        source = _transform(np.asarray(values, dtype=float), kind, np.log)
        if mapping == "centroid":
            mapped = _centroid_map(old_gp, source, cell, new_gp)
        else:
            mapped = _least_squares_map(old_gp, source, cell, new_gp, patches, scale)
        out[name] = _transform(mapped, kind, np.exp).reshape(
            new_cells.shape[0], q, source.shape[-1]
        )
    return out, int(np.count_nonzero(~inside))
