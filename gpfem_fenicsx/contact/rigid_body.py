"""Rigid bodies as unions of convex polygons, with a prescribed rigid translation.

The structure is rigid (Wriggers 2002): its shape and motion are given.  A body is a union of
convex parts; for a point inside a part the signed face distances s_i = (x - a_i) . n_i
(n_i the outward face normals) are all <= 0, and the face with the largest s_i is the closest:
its depth d = -s_max is the penetration and its normal the contact normal (the dolfinx-0.11
notes, "Rigid contact").  The normal is piecewise constant, so the penalty Jacobian is exact.
A point inside several parts takes the deepest penetration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ConvexPart:
    """A convex polygon, vertices counter-clockwise (m)."""

    vertices: np.ndarray  # (m, 2)

    def __post_init__(self):
        v = np.asarray(self.vertices, dtype=float)
        edges = np.roll(v, -1, axis=0) - v
        cross = (
            edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1]
            - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
        )
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3 or np.any(cross <= 0):
            raise ValueError("a convex part needs >= 3 counter-clockwise vertices, convex")
        object.__setattr__(self, "vertices", v)

    @property
    def normals(self) -> np.ndarray:
        """Outward unit normals of the faces (m, 2): face i runs from vertex i to i + 1."""
        edges = np.roll(self.vertices, -1, axis=0) - self.vertices
        n = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
        return n / np.linalg.norm(n, axis=1)[:, None]

    def penetration(self, points: np.ndarray, offset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Depth d (n,) (0 outside) and normal (n, 2) of points against the part moved by offset."""
        normals = self.normals
        origins = self.vertices + offset
        s = np.einsum("pk,fk->pf", points, normals) - np.einsum("fk,fk->f", origins, normals)
        face = np.argmax(s, axis=1)
        s_max = s[np.arange(points.shape[0]), face]
        depth = np.where(s_max < 0.0, -s_max, 0.0)
        return depth, normals[face]


@dataclass(frozen=True)
class RigidBody:
    """A union of convex parts moving by a prescribed rigid translation."""

    name: str
    parts: tuple[ConvexPart, ...]

    def penetration(self, points: np.ndarray, offset) -> tuple[np.ndarray, np.ndarray]:
        """Deepest penetration over the parts: depth (n,) and contact normal (n, 2)."""
        offset = np.asarray(offset, dtype=float)
        depth = np.zeros(points.shape[0])
        normal = np.zeros((points.shape[0], 2))
        for part in self.parts:
            d, n = part.penetration(points, offset)
            deeper = d > depth
            depth[deeper] = d[deeper]
            normal[deeper] = n[deeper]
        return depth, normal
