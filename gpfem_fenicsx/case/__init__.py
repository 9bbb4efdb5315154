"""Case description: schema, loading, overrides and validation."""

from .convert import apply_overrides, from_dict, to_dict
from .errors import CaseError
from .loader import LoadedCase, list_cases, load_case
from .schema import (
    Annulus,
    Case,
    ContactSpec,
    Dirichlet,
    Disk,
    DrainedBoundary,
    Hencky,
    HydraulicsSpec,
    Loading,
    MeshSpec,
    OutputSpec,
    PointProbe,
    Pressure,
    Quadrilateral,
    Rectangle,
    RefineBox,
    RemeshingSpec,
    RigidBodySpec,
    SolverSpec,
    TimeSegment,
    ToolProbe,
    Traction,
)

__all__ = [
    "Annulus", "Case", "CaseError", "ContactSpec", "Dirichlet", "Disk", "DrainedBoundary",
    "Hencky",
    "HydraulicsSpec", "LoadedCase", "Loading", "MeshSpec", "OutputSpec", "PointProbe",
    "Pressure", "Quadrilateral", "Rectangle", "RefineBox",
    "RemeshingSpec", "RigidBodySpec", "SolverSpec", "TimeSegment", "ToolProbe", "Traction",
    "apply_overrides", "from_dict", "list_cases", "load_case", "to_dict",
]  # fmt: skip
