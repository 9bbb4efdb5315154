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
The frozen face is a plane (y - v) . n = 0 in the part's frame (y = x - offset): the face
itself, or on a smoothed part the tangent plane below.

With a ``smoothing`` length delta > 0 a part is instead the set phi(y) < 0 of the smooth
maximum of its face distances,

    phi(y) = delta log sum_i exp(s_i(y) / delta),   max_i s_i <= phi <= max_i s_i + delta log m,

(the log-sum-exp: the polygon with its corners cut by at most delta log m, a face unchanged
a few delta away from its ends).  Its gradient grad phi = sum_i w_i n_i, the weights
w_i = exp((s_i - phi) / delta) summing to 1, turns continuously round every corner.  A point's
plane for the step is the linearisation of phi at its step-start position y0,

    phi(y) ~ phi(y0) + grad phi(y0) . (y - y0),  n = grad phi(y0) / |grad phi(y0)|,

scaled to a distance: which, for delta -> 0, is the entry face again.  Within a step the
normal stays constant (the Jacobian exact, as with the faces), and from step to step it turns
with the point as it slides round a corner instead of jumping from one face to the next.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def plane_depth(points: np.ndarray, offset, plane) -> np.ndarray:
    """Signed depth (v + offset - x) . n (n,) of points x below their planes (n, v).

    Negative outside: the depth from a point's frozen entry plane (``ConvexPart.entry_planes``).
    """
    n, v = plane
    return np.einsum("pk,pk->p", v + np.asarray(offset, float), n) - np.einsum(
        "pk,pk->p", points, n)  # fmt: skip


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

    def smooth_state(self, points: np.ndarray, offset, smoothing: float):
        """Signed depth -phi (n,) (negative outside) and grad phi (n, 2) of the smoothed part.

        phi the log-sum-exp of the face distances over ``smoothing`` (module docstring),
        evaluated as s_max + delta log sum_i exp((s_i - s_max) / delta) so that no
        exponential overflows.
        """
        s = self.signed_distances(points, offset)
        s_max = s.max(axis=1, keepdims=True)
        e = np.exp((s - s_max) / smoothing)
        total = e.sum(axis=1, keepdims=True)
        phi = s_max[:, 0] + smoothing * np.log(total[:, 0])
        return -phi, (e / total) @ self.normals

    def entry_planes(self, points: np.ndarray, offset, smoothing: float = 0.0):
        """Each point's plane for the step: unit normal n (n, 2), a point v (n, 2) on it.

        In the part's frame the plane's signed distance is s(y) = (y - v) . n.

        ``smoothing`` 0: the entry face (v its first vertex); > 0: the tangent plane of the
        smoothed part at the point, v = y0 + (-phi(y0)) / |grad phi(y0)| n.
        """
        if smoothing <= 0.0:
            face = self.entry_faces(points, offset)
            return self.normals[face], self.vertices[face]
        signed, grad = self.smooth_state(points, offset, smoothing)
        length = np.maximum(np.linalg.norm(grad, axis=1), 1e-300)
        n = grad / length[:, None]
        y0 = np.asarray(points, float) - np.asarray(offset, float)
        return n, y0 + (signed / length)[:, None] * n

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

    def penetration(self, points: np.ndarray, offset, planes=None,
                    smoothing: float = 0.0) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """Depth d (n,) (0 outside) and normal (n, 2) against the part moved by offset.

        With ``planes`` (``entry_planes``) the depth of a point inside is measured from its
        plane; otherwise from the closest face (``smoothing`` 0) or as -phi along the unit
        grad phi (smoothing > 0).  Inside means inside the polygon, or phi < 0 when smoothed.
        """
        if smoothing > 0.0:
            signed, grad = self.smooth_state(points, offset, smoothing)
            inside = signed > 0.0
            if planes is None:
                n = grad / np.maximum(np.linalg.norm(grad, axis=1), 1e-300)[:, None]
                return np.where(inside, signed, 0.0), n
        else:
            s = self.signed_distances(points, offset)
            inside = np.max(s, axis=1) < 0.0
            if planes is None:
                face = np.argmax(s, axis=1)
                depth = np.where(inside, -s[np.arange(points.shape[0]), face], 0.0)
                return depth, self.normals[face]
        depth = plane_depth(points, offset, planes)
        return np.where(inside, np.maximum(depth, 0.0), 0.0), planes[0]


@dataclass(frozen=True)
class RigidBody:
    """A union of convex parts moving by a prescribed rigid translation.

    ``smoothing`` > 0: every part is the smoothed polygon phi < 0 (module docstring) for the
    depths, normals and entry planes.
    """

    name: str
    parts: tuple[ConvexPart, ...]
    smoothing: float = 0.0

    def swept(self, start: np.ndarray, end: np.ndarray, offset_start, offset_end) -> np.ndarray:
        """True for points whose path crossed any part during the step (n,).

        On a smoothed body a path that crosses a polygon must also reach inside the smoothed
        outline at one of ``samples`` points along it (in the body's frame): a path that only
        grazes a cut corner has not entered the body the contact sees.
        """
        crossed = np.zeros(np.asarray(start).shape[0], dtype=bool)
        for part in self.parts:
            crossed |= part.swept(start, end, offset_start, offset_end)
        if self.smoothing > 0.0 and np.any(crossed):
            a = np.asarray(start, float)[crossed] - np.asarray(offset_start, float)
            b = np.asarray(end, float)[crossed] - np.asarray(offset_end, float)
            reached = np.zeros(a.shape[0], dtype=bool)
            for s in np.linspace(0.0, 1.0, self.samples):
                reached |= self.smooth_state(a + s * (b - a), np.zeros(2))[0] > 0.0
            crossed[crossed] = reached
        return crossed

    #: points along a path tested against the smoothed outline (``swept``)
    samples = 17

    def smooth_state(self, points: np.ndarray, offset) -> tuple[np.ndarray, np.ndarray]:
        """Signed depth -phi (n,) and grad phi (n, 2) of the deepest smoothed part."""
        signed = np.full(points.shape[0], -np.inf)
        grad = np.zeros((points.shape[0], 2))
        for part in self.parts:
            d, g = part.smooth_state(points, offset, self.smoothing)
            deeper = d > signed
            signed[deeper], grad[deeper] = d[deeper], g[deeper]
        return signed, grad

    def onto_outline(self, points: np.ndarray, offset, iterations: int = 4) -> np.ndarray:
        """Points moved on to the smoothed outline phi = 0 of the deepest part (a copy).

        Newton on phi along its gradient, y <- y - phi(y) grad phi / |grad phi|^2, from points
        on or near the polygon (a polygon vertex is outside the smoothed part by up to
        delta log m); without smoothing the points are returned unchanged.
        """
        y = np.array(points, dtype=float, copy=True)
        if self.smoothing <= 0.0:
            return y
        for _ in range(iterations):
            signed, grad = self.smooth_state(y, offset)
            y += (signed / np.maximum(np.einsum("pk,pk->p", grad, grad), 1e-300))[:, None] * grad
        return y

    def entry_planes(self, points: np.ndarray, offset) -> list[tuple[np.ndarray, np.ndarray]]:
        """Every point's plane for the step (``ConvexPart.entry_planes``) for every part."""
        return [part.entry_planes(points, offset, self.smoothing) for part in self.parts]

    def penetration(self, points: np.ndarray, offset, planes=None) -> tuple[np.ndarray, np.ndarray]:
        """Deepest penetration over the parts: depth (n,) and contact normal (n, 2)."""
        offset = np.asarray(offset, dtype=float)
        depth = np.zeros(points.shape[0])
        normal = np.zeros((points.shape[0], 2))
        for k, part in enumerate(self.parts):
            d, n = part.penetration(points, offset, None if planes is None else planes[k],
                                    self.smoothing)  # fmt: skip
            deeper = d > depth
            depth[deeper] = d[deeper]
            normal[deeper] = n[deeper]
        return depth, normal
