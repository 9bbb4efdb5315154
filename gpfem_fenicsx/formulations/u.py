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
from .kinematics import deformation_gradient, grad_components
from .terms import follower_pressure, internal_work, mixed_forms

VOLUME_RATIO = KinematicHistory("volume_ratio", 1, (1.0,))
DISPLACEMENT = FieldSpec("displacement", (2,), 1, incremental=True)


class DisplacementFormulation:
    """The ``u`` formulation: unknown displacement increment, no auxiliary fields."""

    name = "u"
    requirements = Requirements(unknowns=(DISPLACEMENT,), kinematic_history=(VOLUME_RATIO,))
    #: nodal field that replaces the kernel's mean stress in the output (none here).
    mean_stress_field = None

    def __init__(self, scene):
        self.scene = scene
        du, v = scene.parts["displacement"], scene.tests["displacement"]
        f = deformation_gradient(du, scene.radius)
        f_invT = ufl.inv(f).T

        def stress_part(S):
            return internal_work(S * f_invT, v, scene)

        self.residual, self.jacobian = mixed_forms(
            scene, stress_part, follower_pressure(scene, f, v), f
        )
        #: UFL input of the material kernel: the 5 components of f.
        self.kinematic_input = grad_components(f)
        #: kinematic history updates at commit (J_{n+1} = J_n det f).
        J_n = scene.history_functions["volume_ratio"][0]
        self.history_update = {"volume_ratio": J_n * ufl.det(f)}
        self.cauchy_divisor = "volume_ratio"
