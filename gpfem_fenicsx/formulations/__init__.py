"""Weak formulations, registered by the names of their unknowns."""

from __future__ import annotations

from .u import DisplacementFormulation

FORMULATIONS = {cls.name: cls for cls in (DisplacementFormulation,)}


def get_formulation(name: str):
    """The formulation class ``name``; KeyError lists the valid names."""
    try:
        return FORMULATIONS[name]
    except KeyError:
        raise KeyError(f"unknown formulation {name!r}; valid: {', '.join(FORMULATIONS)}") from None
