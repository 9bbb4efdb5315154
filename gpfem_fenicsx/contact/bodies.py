"""The case's rigid bodies and their motion, and the geometry queries the remesher makes.

A :class:`BodySet` holds each body's shape and prescribed motion (``displacement_x``,
``displacement_y`` as expressions of the load factor) with two positions: ``offsets`` at the
end of the step being solved and ``previous_offsets`` at the last converged step.  The
remesher sees the bodies at their converged position through the ``particles.bodies.Bodies``
protocol (``penetration_depths``, ``project_outside``, ``wrap_paths``).
"""

from __future__ import annotations

import numpy as np

from gpfem_fenicsx.case.expressions import CompiledExpression

from .rigid_body import ConvexPart, RigidBody


class BodySet:
    """Rigid bodies, their motion, and their positions at the step's end and start."""

    def __init__(self, specs, names: dict):
        """``specs``: the case's ``RigidBodySpec`` tuple; ``names``: the expression namespace."""
        self.bodies: list[RigidBody] = []
        self._motion = []
        #: per body (zone levels relative to the body, zone names) for the zoned forces
        self.zones: list[tuple[np.ndarray, tuple[str, ...]]] = []
        for i, b in enumerate(specs):
            parts = tuple(ConvexPart(np.reshape(np.asarray(p, float), (-1, 2))) for p in b.parts)
            self.bodies.append(RigidBody(b.name, parts, float(b.smoothing)))
            self._motion.append(tuple(
                CompiledExpression(f"contact.bodies.{i}.displacement_{c}",
                                   getattr(b, f"displacement_{c}"), names, ("t",))
                for c in ("x", "y")
            ))  # fmt: skip
            self.zones.append((np.asarray(b.zones, dtype=float), tuple(b.zone_names)))
        self.offsets = [self._offset(k, 0.0) for k in range(len(self.bodies))]
        self.previous_offsets = [o.copy() for o in self.offsets]

    def __len__(self) -> int:
        return len(self.bodies)

    def _offset(self, k: int, t: float) -> np.ndarray:
        mx, my = self._motion[k]
        return np.array([float(mx(t=t)), float(my(t=t))])

    def move_to(self, t: float) -> None:
        """Positions at the end of the step to load factor t."""
        self.offsets = [self._offset(k, t) for k in range(len(self.bodies))]

    def commit(self) -> None:
        """The step's end positions become the converged ones."""
        self.previous_offsets = [o.copy() for o in self.offsets]

    def take_over(self, previous_offsets, offsets) -> None:
        """Set both positions (a new epoch after a remesh, or a resume)."""
        self.previous_offsets = [np.asarray(o, dtype=float).copy() for o in previous_offsets]
        self.offsets = [np.asarray(o, dtype=float).copy() for o in offsets]

    def lowest(self, k: int) -> float:
        """Height of body k's lowest point, at its current position."""
        parts = self.bodies[k].parts
        return min(float(p.vertices[:, 1].min()) for p in parts) + float(self.offsets[k][1])

    def deepest(self, points: np.ndarray) -> dict[str, float]:
        """Per body, the largest depth of ``points`` inside it (current position; 0 if none)."""
        return {body.name: float(body.penetration(points, offset)[0].max(initial=0.0))
                for body, offset in zip(self.bodies, self.offsets)}  # fmt: skip

    # ------------------------------------------------------------ the remesher's view
    def penetration_depths(self, points: np.ndarray) -> np.ndarray:
        """(bodies, k) depth of each point inside each body (converged position; <= 0 out)."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        depths = np.zeros((len(self.bodies), points.shape[0]))
        for k, (body, offset) in enumerate(zip(self.bodies, self.previous_offsets)):
            depths[k] = body.penetration(points, offset)[0]
        return depths

    def project_outside(self, points: np.ndarray) -> np.ndarray:
        """Points inside a body moved onto its surface along the closest face's normal."""
        out = np.array(points, dtype=float, copy=True)
        for body, offset in zip(self.bodies, self.previous_offsets):
            depth, n = body.penetration(out, offset)
            out += depth[:, None] * n
        return out

    def wrap_paths(self, starts: np.ndarray, ends: np.ndarray, reach: float = 0.1) -> list:
        """The bodies' outlines that boundary chords a -> b cut off (converged position).

        A tool's corner narrower than the particle spacing can pass between two boundary
        particles: their chord then crosses the tool and the cell behind it holds the corner,
        which the nodal contact cannot see.  For each chord whose line crosses a convex part
        between s = -reach and 1 + reach (its ends on or near the tool) the outline on the
        soil side (the left of a -> b) is returned as (chord index, path (k + 2, 2) from
        near a to near b, protrusion: the largest distance of the path from the chord); on a
        smoothed body the path is moved on to the smoothed outline.
        """
        starts = np.asarray(starts, float)
        ends = np.asarray(ends, float)
        found = {}
        for body, offset in zip(self.bodies, self.previous_offsets):
            for part in body.parts:
                s_in, s_out = part.line_interval(starts, ends, offset)
                crossing = (s_in < s_out) & (s_in > -reach) & (s_out < 1.0 + reach)
                for i in np.flatnonzero(crossing):
                    path, height = part.arc_left_of(starts[i], ends[i], offset)
                    if body.smoothing > 0.0:  # the outline the contact sees
                        path = body.onto_outline(path, offset)
                        chord = ends[i] - starts[i]
                        rel = path - starts[i]
                        height = float(np.max(chord[0] * rel[:, 1] - chord[1] * rel[:, 0])
                                       / max(float(np.hypot(*chord)), 1e-300))  # fmt: skip
                    if height > found.get(i, (None, 0.0))[1]:
                        found[i] = (path, height)
        return [(i, path, height) for i, (path, height) in sorted(found.items())]
