"""The rigid bodies as the remesher sees them: a small protocol and the rules drawn from it.

The particle manager does not know about contact: it asks the bodies (at their last
converged position) how deep points lie inside them, for points moved onto their surface and
for the outlines a boundary chord cuts off (``contact.nodal.NodalContact`` implements it).
From those answers :func:`body_rules` makes the remesher's three contact rules:

- no particle is inserted deeper inside a body than twice the penetration the penalty
  leaves at the particles in contact (its 0.9 quantile, so one particle driven deep into a
  tool does not licence new ones inside it);
- boundary particles deeper than max(a quarter of the contact spacing, 4 x that
  penetration) are removed (their penalty force stalls Newton), and interior ones inside a
  body at any depth (the nodal contact never sees them);
- with ``wrap_bodies``, a long boundary edge whose chord crosses a body is split with its
  new particles on the body's outline (``adapt``'s ``project`` and ``wrap``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

#: quantile of the depths inside a body taken as the penalty's typical penetration
PENETRATION_QUANTILE = 0.9
#: new particles may lie this many typical penetrations inside a body
INSERT_ALLOWANCE = 2.0
#: boundary particles deeper than this many typical penetrations are removed ...
DEEP_PENETRATIONS = 4.0
#: ... or than this fraction of the contact spacing, whichever is larger
DEEP_SPACING = 0.25


class Bodies(Protocol):
    """What the remesher asks of the rigid bodies (their last converged position)."""

    def penetration_depths(self, points: np.ndarray) -> np.ndarray:
        """(bodies, k) depth of each point inside each body (<= 0 outside)."""

    def project_outside(self, points: np.ndarray) -> np.ndarray:
        """(k, 2) the points inside a body moved onto its surface."""

    def wrap_paths(self, starts: np.ndarray, ends: np.ndarray) -> list:
        """[(chord index, outline path, protrusion), ...] of the chords that cut a body off."""


@dataclass(frozen=True)
class BodyRules:
    """The contact rules of one remesh, as ``adapt`` takes them (None: rule off)."""

    forbidden: Callable[[np.ndarray], np.ndarray] | None = None
    project: Callable[[np.ndarray], np.ndarray] | None = None
    deep: np.ndarray | None = None
    wrap: Callable | None = None

    @property
    def wraps(self) -> bool:
        """Whether boundary chords are wrapped round the bodies."""
        return self.project is not None or self.wrap is not None

    def unwrapped(self) -> BodyRules:
        """The same rules without wrapping (the fallback when wrapping fails)."""
        return replace(self, project=None, wrap=None)


def typical_penetration(depths: np.ndarray) -> float:
    """The ``PENETRATION_QUANTILE`` of the positive depths (0 if no point is inside)."""
    inside = np.asarray(depths)[np.asarray(depths) > 0.0]
    return float(np.quantile(inside, PENETRATION_QUANTILE)) if inside.size else 0.0


def body_rules(bodies: Bodies | None, points: np.ndarray, boundary: np.ndarray,
               in_contact: np.ndarray, spacing: float, wrap: bool) -> BodyRules:  # fmt: skip
    """The remesh's contact rules (module docstring) for the cloud ``points``.

    Args:
        bodies: the rigid bodies, or None (no rule).
        points: (n, 2) particles.
        boundary: (k, 2) boundary edges.
        in_contact: (n,) bool, particles touching a body.
        spacing: the particle spacing at contact (0: no removal of deep particles).
        wrap: split chords crossing a body with particles on its outline.
    """
    if bodies is None:
        return BodyRules()
    reach = typical_penetration(bodies.penetration_depths(points[in_contact]))

    def forbidden(candidates, allowance=INSERT_ALLOWANCE * reach):
        return np.any(bodies.penetration_depths(candidates) > allowance, axis=0)

    deep = None
    if spacing > 0:
        depths = bodies.penetration_depths(points)
        deep = np.any(depths > max(DEEP_SPACING * spacing, DEEP_PENETRATIONS * reach), axis=0)
        interior = np.ones(points.shape[0], dtype=bool)
        interior[boundary.ravel()] = False
        deep |= interior & np.any(depths > 0.0, axis=0)
    if not wrap:
        return BodyRules(forbidden, None, deep, None)
    return BodyRules(forbidden, bodies.project_outside, deep, bodies.wrap_paths)
