"""Weak formulations, registered by the names of their unknowns."""

from __future__ import annotations

from .hydro import (
    DisplacementEffectivePressurePorePressureFormulation,
    DisplacementPorePressureFormulation,
    DisplacementVolumePorePressureFormulation,
)
from .u import DisplacementFormulation
from .u_j import DisplacementVolumeFormulation
from .u_j_p import DisplacementVolumePressureFormulation
from .u_p import DisplacementPressureFormulation

FORMULATIONS = {
    cls.name: cls
    for cls in (
        DisplacementFormulation,
        DisplacementPressureFormulation,
        DisplacementVolumeFormulation,
        DisplacementVolumePressureFormulation,
        DisplacementPorePressureFormulation,
        DisplacementVolumePorePressureFormulation,
        DisplacementEffectivePressurePorePressureFormulation,
    )
}


def get_formulation(name: str):
    """The formulation class ``name``; KeyError lists the valid names."""
    try:
        return FORMULATIONS[name]
    except KeyError:
        raise KeyError(f"unknown formulation {name!r}; valid: {', '.join(FORMULATIONS)}") from None
