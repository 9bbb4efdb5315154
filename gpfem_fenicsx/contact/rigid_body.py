"""Rigid bodies as unions of convex polygons, with a prescribed rigid translation.

The structure is rigid (Wriggers 2002): its shape and motion are given.  A body is a union of
convex parts; for a point inside a part the signed face distances s_i = (x - a_i) . n_i
(n_i the outward face normals) are all <= 0, and the face with the largest s_i is the closest:
its depth d = -s_max is the penetration and its normal the contact normal (the dolfinx-0.11
notes, "Rigid contact").  The normal is piecewise constant, so the penalty Jacobian is exact.
A point inside several parts takes the deepest penetration.

Within a step the face of each point is frozen at its *entry face*: the face with the largest
signed distance at the start of the step (for a point outside, the face it crosses; ties go
to the first face).  The closest-face rule alone flips a node near a corner to the side face
as soon as its depth exceeds its distance to the side, which made the active set chatter at
the footing edge on fine meshes; with the entry face the normal is constant within a step.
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

    def signed_distances(self, points: np.ndarray, offset) -> np.ndarray:
        """S (n, faces): (x - a_i) . n_i for the part moved by offset; all < 0 inside."""
        normals = self.normals
        origins = self.vertices + np.asarray(offset, dtype=float)
        return np.einsum("pk,fk->pf", points, normals) - np.einsum("fk,fk->f", origins, normals)

    def entry_faces(self, points: np.ndarray, offset) -> np.ndarray:
        """Face index (n,) of the largest signed distance (the face a point enters by)."""
        return np.argmax(self.signed_distances(points, offset), axis=1)

    def swept(self, start: np.ndarray, end: np.ndarray, offset_start, offset_end) -> np.ndarray:
        """True for points whose path crossed the part during a step (n,).

        In the part's frame a point moves on the segment a + s (b - a), s in [0, 1], with
        a = start - offset_start and b = end - offset_end; it is inside where every
        (a + s (b - a) - v_i) . n_i < 0.  Liang-Barsky clipping against the faces: the
        segment enters the part from outside when the clipped interval (s_in, s_out) is not
        empty with s_in > 0.  A point that ends outside after passing through (tunnelling) is
        caught; a point that starts inside (the penalty leaves touching nodes slightly
        inside) and leaves is not.
        """
        a = np.asarray(start, float) - np.asarray(offset_start, float)
        b = np.asarray(end, float) - np.asarray(offset_end, float)
        s_in, s_out = self._clip(a, b - a)
        s_in, s_out = np.maximum(s_in, 0.0), np.minimum(s_out, 1.0)  # the segment only
        return (s_in > 0.0) & (s_in < s_out)

    def _clip(self, a: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Liang-Barsky: the interval (s_in, s_out) of the lines a + s d (part frame) inside.

        Inside where (a + s d - v_i) . n_i < 0 for every face i; a line parallel to a face
        and outside it misses (s_in = +inf, s_out = -inf); -inf / +inf where no face bounds.
        """
        normals = self.normals
        num = np.einsum("pk,fk->pf", a, normals) - np.einsum("fk,fk->f", self.vertices, normals)
        den = np.einsum("pk,fk->pf", d, normals)
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = -num / den
        s_in = np.max(np.where(den < 0.0, bound, -np.inf), axis=1)
        s_out = np.min(np.where(den > 0.0, bound, np.inf), axis=1)
        miss = np.any((den == 0.0) & (num >= 0.0), axis=1)
        return np.where(miss, np.inf, s_in), np.where(miss, -np.inf, s_out)

    def line_interval(self, start: np.ndarray, end: np.ndarray, offset) -> tuple:
        """Where the lines x = a + s (b - a) cross the part moved by offset: (s_in, s_out).

        The infinite lines clipped against every face (``_clip``); a line misses the part
        when s_in >= s_out (both (k,)).
        """
        a = np.asarray(start, float) - np.asarray(offset, float)
        return self._clip(a, np.asarray(end, float) - np.asarray(start, float))

    def arc_left_of(self, start, end, offset) -> tuple[np.ndarray, float]:
        """The part's outline on the left of the directed chord a -> b, from a's side to b's.

        The chord's line cuts the convex part into two convex pieces; the vertices strictly
        on its left (cross(b - a, v - a) > 0) form one run of the counter-clockwise outline,
        which, walked backwards, goes from the entry point near a to the exit point near b.
        Returns (points (k + 2, 2): entry point, the run, exit point; the protrusion, the
        largest distance of a vertex from the line).  k = 0 and a protrusion of 0 when no
        vertex is on the left.
        """
        a = np.asarray(start, float)
        b = np.asarray(end, float)
        d = b - a
        length = float(np.hypot(*d))
        v = self.vertices + np.asarray(offset, float)
        height = (d[0] * (v[:, 1] - a[1]) - d[1] * (v[:, 0] - a[0])) / max(length, 1e-300)
        left = height > 0.0
        s_in, s_out = self.line_interval(a[None], b[None], offset)
        if not left.any() or not s_in[0] < s_out[0]:
            return np.vstack([a, b]), 0.0
        m = v.shape[0]
        first = next(i for i in range(m) if left[i] and not left[i - 1])  # the run's start
        run = [(first + j) % m for j in range(int(left.sum()))]
        arc = v[run[::-1]]
        ends = a + np.array([s_in[0], s_out[0]])[:, None] * d
        return np.vstack([ends[0], arc, ends[1]]), float(height.max())

    def penetration(self, points: np.ndarray, offset, faces=None) -> tuple[np.ndarray, np.ndarray]:
        """Depth d (n,) (0 outside) and normal (n, 2) against the part moved by offset.

        With ``faces`` (entry faces) the depth is measured from those faces; otherwise from
        the closest one.
        """
        s = self.signed_distances(points, offset)
        inside = np.max(s, axis=1) < 0.0
        face = np.argmax(s, axis=1) if faces is None else faces
        s_face = s[np.arange(points.shape[0]), face]
        depth = np.where(inside, -s_face, 0.0)
        return depth, self.normals[face]


@dataclass(frozen=True)
class RigidBody:
    """A union of convex parts moving by a prescribed rigid translation."""

    name: str
    parts: tuple[ConvexPart, ...]

    def swept(self, start: np.ndarray, end: np.ndarray, offset_start, offset_end) -> np.ndarray:
        """True for points whose path crossed any part during the step (n,)."""
        crossed = np.zeros(np.asarray(start).shape[0], dtype=bool)
        for part in self.parts:
            crossed |= part.swept(start, end, offset_start, offset_end)
        return crossed

    def entry_faces(self, points: np.ndarray, offset) -> list[np.ndarray]:
        """Entry face of every point for every part."""
        return [part.entry_faces(points, offset) for part in self.parts]

    def penetration(self, points: np.ndarray, offset, faces=None) -> tuple[np.ndarray, np.ndarray]:
        """Deepest penetration over the parts: depth (n,) and contact normal (n, 2)."""
        offset = np.asarray(offset, dtype=float)
        depth = np.zeros(points.shape[0])
        normal = np.zeros((points.shape[0], 2))
        for k, part in enumerate(self.parts):
            d, n = part.penetration(points, offset, None if faces is None else faces[k])
            deeper = d > depth
            depth[deeper] = d[deeper]
            normal[deeper] = n[deeper]
        return depth, normal
