"""Total strain of the particles from their original positions (post-processing, numpy only).

An updated-Lagrangian run with remeshing keeps no total deformation gradient at the Gauss
points, but every particle carries its original position X (new particles get an interpolated
one).  On the current P1 triangulation X(x) is linear per cell, so the inverse deformation
gradient is exact per cell: F^-1 = dX/dx, and in axisymmetry F^-1_theta = R / r.
"""

from __future__ import annotations

import numpy as np


def inverse_deformation_gradient(points: np.ndarray, reference: np.ndarray, cells: np.ndarray,
                                 axisymmetric: bool = False) -> np.ndarray:  # fmt: skip
    """(m, 3, 3) F^-1 = dX/dx per P1 cell (x, y, hoop), from current and original positions.

    dX/dx = [X_2 - X_1, X_3 - X_1] [x_2 - x_1, x_3 - x_1]^-1 in the plane; the hoop entry is
    R / r at the centroid in axisymmetry (1 in plane strain).
    """
    x, X = points[cells], reference[cells]
    dx = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]], axis=2)  # columns: edge vectors
    dX = np.stack([X[:, 1] - X[:, 0], X[:, 2] - X[:, 0]], axis=2)
    out = np.zeros((cells.shape[0], 3, 3))
    out[:, :2, :2] = dX @ np.linalg.inv(dx)
    out[:, 2, 2] = 1.0
    if axisymmetric:
        r, r0 = x[:, :, 0].mean(axis=1), X[:, :, 0].mean(axis=1)
        out[:, 2, 2] = np.where(r > 0.0, r0 / np.where(r > 0.0, r, 1.0), 1.0)
    return out


def almansi_strain(points: np.ndarray, reference: np.ndarray, cells: np.ndarray,
                   axisymmetric: bool = False) -> np.ndarray:  # fmt: skip
    """(m, 4) Euler-Almansi strain e = (1 - F^-T F^-1) / 2 per cell: [xx, yy, xy, hoop].

    The seed's sampler measure (Monforte et al; e.g. Holzapfel 2000, eq. 2.80).
    """
    finv = inverse_deformation_gradient(points, reference, cells, axisymmetric)
    e = 0.5 * (np.eye(3) - np.einsum("cki,ckj->cij", finv, finv))
    return np.stack([e[:, 0, 0], e[:, 1, 1], e[:, 0, 1], e[:, 2, 2]], axis=1)


def stretch_strain(e_tt: np.ndarray) -> np.ndarray:
    """Engineering strain (ds - dS)/dS of a fibre along t from its Almansi component t.e.t.

    ds^2 (1 - 2 t.e.t) = dS^2, so eps_t = 1 / sqrt(1 - 2 t.e.t) - 1 (positive in extension).
    """
    return 1.0 / np.sqrt(1.0 - 2.0 * np.asarray(e_tt)) - 1.0


def axis_profile(points: np.ndarray, cells: np.ndarray, values: np.ndarray, axis_x: float = 0.0,
                 tolerance: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Cell values averaged (area-weighted) at each particle on the line x = axis_x.

    Returns (y of the particles, sorted; (k, ...) values).  Particles repeated in several
    pieces of a gathered mesh (ghosts) are merged by their coordinate.
    """
    x = points[cells]
    area = 0.5 * np.abs(
        (x[:, 1, 0] - x[:, 0, 0]) * (x[:, 2, 1] - x[:, 0, 1])
        - (x[:, 2, 0] - x[:, 0, 0]) * (x[:, 1, 1] - x[:, 0, 1])
    )
    on_axis = np.abs(points[:, 0] - axis_x) <= tolerance
    hits = on_axis[cells]
    cell_index, corner = np.nonzero(hits)
    if cell_index.size == 0:
        return np.zeros(0), np.zeros((0, *values.shape[1:]))
    y = points[cells[cell_index, corner], 1]
    levels, which = np.unique(np.round(y, 12), return_inverse=True)
    weight = area[cell_index]
    total = np.zeros(levels.size)
    np.add.at(total, which, weight)
    flat = values.reshape(values.shape[0], -1)[cell_index] * weight[:, None]
    summed = np.zeros((levels.size, flat.shape[1]))
    np.add.at(summed, which, flat)
    return levels, (summed / total[:, None]).reshape((levels.size, *values.shape[1:]))
