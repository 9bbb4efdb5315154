"""Array geometry of a triangulated node cloud (no dolfinx): areas, edges, angles, boundary.

Conventions: ``points`` (n, 2) float, ``cells`` (m, 3) int64; boundary edges (k, 2) are
oriented with the domain on their left (counter-clockwise around the domain).
"""

from __future__ import annotations

import numpy as np


def signed_areas(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """A = ((x1 - x0) x (x2 - x0)) / 2 per cell; positive for counter-clockwise cells."""
    p0, p1, p2 = points[cells[:, 0]], points[cells[:, 1]], points[cells[:, 2]]
    d1, d2 = p1 - p0, p2 - p0
    return 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])


def orient_counter_clockwise(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Copy of ``cells`` with the clockwise ones reversed."""
    out = np.array(cells, dtype=np.int64, copy=True)
    flip = signed_areas(points, out) < 0
    out[flip] = out[flip][:, ::-1]
    return out


def minimum_angles(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Smallest interior angle of each cell (degrees)."""
    p = points[cells]  # (m, 3, 2)
    angles = []
    for k in range(3):
        a = p[:, (k + 1) % 3] - p[:, k]
        b = p[:, (k + 2) % 3] - p[:, k]
        cos = np.einsum("ij,ij->i", a, b) / np.maximum(
            np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-300
        )
        angles.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return np.min(angles, axis=0)


def shape_quality(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Q = 4 sqrt(3) A / (l_1^2 + l_2^2 + l_3^2) per cell: 1 equilateral, 0 degenerate."""
    p = points[cells]
    squares = sum(np.sum((p[:, (k + 1) % 3] - p[:, k]) ** 2, axis=1) for k in range(3))
    return 4.0 * np.sqrt(3.0) * np.abs(signed_areas(points, cells)) / np.maximum(squares, 1e-300)


def cell_angles(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """(m, 3) interior angle (degrees) at each vertex of each cell."""
    p = points[cells]
    out = np.empty(cells.shape, dtype=float)
    for k in range(3):
        a = p[:, (k + 1) % 3] - p[:, k]
        b = p[:, (k + 2) % 3] - p[:, k]
        cos = np.einsum("ij,ij->i", a, b) / np.maximum(
            np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-300
        )
        out[:, k] = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return out


def cell_sizes(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Equilateral-equivalent edge length h = sqrt(4 A / sqrt 3) of each cell."""
    return np.sqrt(4.0 * np.abs(signed_areas(points, cells)) / np.sqrt(3.0))


def unique_edges(cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique undirected edges (e, 2) sorted per row, and the edge of each cell side (m, 3).

    Side k of a cell joins its vertices k and k + 1.
    """
    sides = np.stack([cells, np.roll(cells, -1, axis=1)], axis=2).reshape(-1, 2)
    keys = np.sort(sides, axis=1)
    edges, inverse = np.unique(keys, axis=0, return_inverse=True)
    return edges, inverse.reshape(-1, 3)


def boundary_edges(cells: np.ndarray) -> np.ndarray:
    """Edges used by one cell only, oriented as in that (counter-clockwise) cell."""
    sides = np.stack([cells, np.roll(cells, -1, axis=1)], axis=2).reshape(-1, 2)
    keys = np.sort(sides, axis=1)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    return sides[counts[inverse.ravel()] == 1]


def polygon_area(points: np.ndarray, edges: np.ndarray) -> float:
    """Area enclosed by oriented boundary edges (shoelace; holes count negative)."""
    a, b = points[edges[:, 0]], points[edges[:, 1]]
    return 0.5 * float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]))


def mean_edge_length_at_nodes(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Mean length of the edges meeting at each node (the particle's local mesh size)."""
    edges, _ = unique_edges(cells)
    length = np.linalg.norm(points[edges[:, 1]] - points[edges[:, 0]], axis=1)
    n = points.shape[0]
    total = np.bincount(edges.ravel(), np.repeat(length, 2), minlength=n)
    count = np.bincount(edges.ravel(), minlength=n)
    return total / np.maximum(count, 1)


def directed_side_lookup(cells: np.ndarray, edges: np.ndarray, num_points: int):
    """For each directed edge (a, b): the cell having the side a -> b and its side index k.

    Side k of a cell runs from its vertex k to vertex k + 1; (-1, -1) where no cell has it.
    """
    sides = np.stack([cells, np.roll(cells, -1, axis=1)], axis=2).reshape(-1, 2)
    keys = sides[:, 0] * num_points + sides[:, 1]
    order = np.argsort(keys)
    wanted = edges[:, 0] * num_points + edges[:, 1]
    pos = np.clip(np.searchsorted(keys[order], wanted), 0, keys.size - 1)
    found = keys[order][pos] == wanted
    flat = np.where(found, order[pos], -1)
    return np.where(found, flat // 3, -1), np.where(found, flat % 3, -1)
