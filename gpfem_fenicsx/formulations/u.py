"""Irreducible displacement formulation ``u`` (P1 displacements), Updated Lagrangian.

Weak form on the last converged configuration Omega_n (mesh coordinates), after pulling the
current-configuration balance  int_{Omega_{n+1}} sigma : grad_x v da = ext  back by f:

    R(du; v) = int_{Omega_n} S f^{-T} : grad3(v) R^a dV  +  follower pressures

with S = j sigma = tau / J_n (Kirchhoff stress relative to Omega_n, from the kernel), R^a = R
in axisymmetry (2 pi dropped) and 1 in plane strain (de Souza Neto et al 2008, ch. 15).  The
kernel sees f.  Tangent: ``terms.mixed_forms``.
"""

from __future__ import annotations

import ufl

from .base import FieldSpec, KinematicHistory, Requirements
from .kinematics import deformation_gradient
from .terms import FormParts, finish, follower_pressure, internal_work

VOLUME_RATIO = KinematicHistory("volume_ratio", 1, (1.0,))
DISPLACEMENT = FieldSpec("displacement", (2,), 1, incremental=True)


def displacement_parts(scene) -> FormParts:
    """The ``u`` form's pieces (module docstring)."""
    du, v = scene.parts["displacement"], scene.tests["displacement"]
    f = deformation_gradient(du, scene.radius)
    f_invT = ufl.inv(f).T

    def stress_part(S):
        return internal_work(S * f_invT, v, scene)

    J_n = scene.history_functions["volume_ratio"][0]
    return FormParts(f, stress_part, follower_pressure(scene, f, v), f,
                     {"volume_ratio": J_n * ufl.det(f)}, "volume_ratio", ufl.det(f))  # fmt: skip


class DisplacementFormulation:
    """The ``u`` formulation: unknown displacement increment, no auxiliary fields."""

    name = "u"
    requirements = Requirements(unknowns=(DISPLACEMENT,), kinematic_history=(VOLUME_RATIO,))
    #: nodal field that replaces the kernel's mean stress in the output (none here).
    mean_stress_field = None

    def __init__(self, scene):
        finish(self, scene, displacement_parts(scene))
