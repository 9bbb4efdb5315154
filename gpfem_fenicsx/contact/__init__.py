"""Rigid-body contact: body geometry and motion, nodal penalty forces (pure numpy)."""

from . import shapes
from .penalty import contact_forces, contact_stiffness
from .rigid_body import ConvexPart, RigidBody

__all__ = ["ConvexPart", "RigidBody", "contact_forces", "contact_stiffness", "shapes"]
