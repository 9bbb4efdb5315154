"""Rigid tool shapes as convex parts (flat x1, y1, x2, y2, ... tuples for ``RigidBodySpec``).

Coordinates: x the radius R in axisymmetry (the axis at x = 0), y the vertical; tools point
down (their tip is their lowest point).  Axisymmetric tools that cross the axis are mirrored
to x < 0 so that nodes on the axis are strictly inside when they touch.
"""

from __future__ import annotations

import math

import numpy as np

from .rigid_body import ConvexPart


def _flat(points) -> tuple[float, ...]:
    part = ConvexPart(np.asarray(points, dtype=float))  # checks convexity and orientation
    return tuple(float(v) for v in part.vertices.ravel())


def footing(width: float, height: float, x0: float, y0: float, corner_radius: float = 0.0,
            arc_points: int = 4) -> tuple[tuple[float, ...], ...]:  # fmt: skip
    """Rectangle [x0, x0 + width] x [y0, y0 + height] (a strip footing, or its half).

    ``corner_radius`` > 0 rounds the bottom-right corner with ``arc_points`` segments (still
    one convex part): the contact normal then turns in steps of 90 / arc_points degrees as
    soil particles pass the edge, instead of switching from the base to the side at once.
    """
    if corner_radius <= 0.0:
        return (_flat([(x0, y0), (x0 + width, y0), (x0 + width, y0 + height),
                       (x0, y0 + height)]),)  # fmt: skip
    cx, cy = x0 + width - corner_radius, y0 + corner_radius
    arc = [(cx + corner_radius * math.sin(a), cy - corner_radius * math.cos(a))
           for a in np.linspace(0.0, 0.5 * math.pi, arc_points + 1)]  # fmt: skip
    return (_flat([(x0, y0), *arc, (x0 + width, y0 + height), (x0, y0 + height)]),)


def cone(radius: float, apex_angle: float, shaft_length: float, tip_y: float,
         shoulder_radius: float = 0.0, arc_points: int = 4,
         tip_radius: float = 0.0):  # fmt: skip
    """Cone (apex angle in degrees, CPT: 60) with its shaft, one convex part about the axis.

    The shoulder is at tip_y + radius / tan(apex_angle / 2); the shaft rises shaft_length above.
    ``shoulder_radius`` > 0 rounds the shoulder with ``arc_points`` segments tangent to the
    cone face and to the shaft (soil particles then turn the corner gradually).
    ``tip_radius`` > 0 rounds the apex the same way (the faces are kept, so the lowest point
    rises to tip_y + tip_radius (1 / sin(apex_angle / 2) - 1)): a sharp apex pushes a single
    particle on the axis ahead of its neighbours and collapses the cells around it.
    """
    if not 0 < apex_angle < 180:
        raise ValueError("apex_angle must be in (0, 180) degrees")
    half = math.radians(apex_angle) / 2
    shoulder = tip_y + radius / math.tan(half)
    top = shoulder + shaft_length
    if shoulder_radius <= 0.0:
        right = [(radius, shoulder)]
    else:
        # the arc's centre lies shoulder_radius inside both the shaft (x = radius) and the
        # face, whose outward normal (cos half, -sin half) is at angle -half
        r = shoulder_radius
        if not 0.0 < r < radius:
            raise ValueError("shoulder_radius must be in (0, radius)")
        cx = radius - r
        cy = tip_y + ((radius - r) * math.cos(half) + r) / math.sin(half)
        start = -half
        right = [(cx + r * math.cos(a), cy + r * math.sin(a))
                 for a in np.linspace(start, 0.0, arc_points + 1)]  # fmt: skip
    apex = [(0.0, tip_y)]
    if tip_radius > 0.0:
        if not tip_radius < radius / 2:
            raise ValueError("tip_radius must be in (0, radius / 2)")
        cy = tip_y + tip_radius / math.sin(half)
        apex = [(tip_radius * math.cos(a), cy + tip_radius * math.sin(a))
                for a in np.linspace(-0.5 * math.pi, -half, arc_points + 1)]  # fmt: skip
        right = apex[1:] + right
        apex = apex[:1]
    left = [(-x, y) for x, y in reversed(right)]
    return (_flat([*apex, *right, (radius, top), (-radius, top), *left]),)


def tube(inner_radius: float, thickness: float, taper: float, tip_radius: float, length: float,
         tip_y: float, arc_points: int = 8):  # fmt: skip
    """Thin-walled tube wall with a cutting shoe, one convex part (the wall section).

    Inner face vertical, outer face tapered at ``taper`` degrees from the vertical down to a
    rounded tip of radius ``tip_radius`` on the inner edge (the seed's sampler: 20 deg taper,
    round tip), wall ``thickness``, counter-clockwise vertices.
    """
    if not 0 < taper < 90:
        raise ValueError("taper must be in (0, 90) degrees")
    if not 0 < tip_radius < thickness:
        raise ValueError("tip_radius must be in (0, thickness)")
    ri, ro, r = inner_radius, inner_radius + thickness, tip_radius
    c = np.array([ri + r, tip_y + r])
    alpha = math.radians(taper)
    top = tip_y + length
    pts = [(ri, top), (ri, tip_y + r)]
    end = 2 * math.pi - alpha  # the arc ends where the taper face is tangent
    for k in range(1, arc_points + 1):
        phi = math.pi + (end - math.pi) * k / arc_points
        pts.append(tuple(c + r * np.array([math.cos(phi), math.sin(phi)])))
    px, py = pts[-1]
    s = (ro - px) / math.sin(alpha)
    shoe_top = py + s * math.cos(alpha)
    if shoe_top >= top:
        raise ValueError("the tube is shorter than its cutting shoe")
    pts += [(ro, shoe_top), (ro, top)]
    return (_flat(pts),)


def round_tube(inner_radius: float, thickness: float, length: float, tip_y: float,
               arc_points: int = 8):  # fmt: skip
    """Thin-walled tube wall ending in a half circle of diameter ``thickness`` (a round tip).

    The lowest point of the wall is (inner_radius + thickness / 2, tip_y); one convex part,
    counter-clockwise.
    """
    if thickness <= 0 or inner_radius < 0:
        raise ValueError("the tube needs inner_radius >= 0 and thickness > 0")
    r = 0.5 * thickness
    if length <= r:
        raise ValueError("the tube is shorter than its round tip")
    c = np.array([inner_radius + r, tip_y + r])
    top = tip_y + length
    arc = [tuple(c + r * np.array([math.cos(phi), math.sin(phi)]))
           for phi in np.linspace(math.pi, 2 * math.pi, arc_points + 1)]  # fmt: skip
    return (_flat([(inner_radius, top), *arc, (inner_radius + thickness, top)]),)


def piston(radius: float, bottom_y: float, height: float):
    """Piston inside a tube: a rectangle across the axis, bottom at bottom_y."""
    return (_flat([(-radius, bottom_y), (radius, bottom_y), (radius, bottom_y + height),
                   (-radius, bottom_y + height)]),)  # fmt: skip
