"""What a formulation declares, and the constitutive split of its residual."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FieldSpec:
    """An unknown field: name, value shape, Lagrange degree, and whether it is an increment.

    ``incremental`` fields (the displacement) are unknowns of the step, reset every step;
    the others (pressure, dilatation) are total values that carry over between steps.
    ``reference``: the value the unknown is a difference from in the forms (theta = 1 + e
    for the dilatation), so that it is known to eps |reference + value| (the round-off
    floor of ``solver.convergence``).
    """

    name: str
    shape: tuple[int, ...]
    degree: int = 1
    incremental: bool = False
    reference: float = 0.0


@dataclass(frozen=True)
class KinematicHistory:
    """Per-Gauss-point kinematic state a formulation keeps besides the material's.

    ``kind`` says how it is mapped between meshes (``particles.transfer.KINDS``).
    """

    name: str
    size: int
    initial: tuple[float, ...]
    kind: str = "positive"


@dataclass(frozen=True)
class Requirements:
    """Fields and history a formulation needs; the scene allocates exactly these."""

    unknowns: tuple[FieldSpec, ...]
    kinematic_history: tuple[KinematicHistory, ...]
    quadrature_degree: int = 1

    @property
    def hydro_mechanical(self) -> bool:
        """True if the formulation solves for the pore pressure (the scene adds the flow)."""
        return any(u.name == "pore_pressure" for u in self.unknowns)
