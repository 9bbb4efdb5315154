"""Nonlinear solver (PETSc SNES) and load stepping."""

from .snes import NonlinearSolver, SolveReport, petsc_options
from .stepping import GaveUp, StepController

__all__ = ["GaveUp", "NonlinearSolver", "SolveReport", "StepController", "petsc_options"]
