"""Mixed displacement-volume formulation ``u-J`` (u-theta, P1-P1) with PPP stabilisation.

Unknowns: displacement increment du and the mixed volume ratio theta, stored as the total
field ``dilatation`` e = theta - 1 (so that the PPP term does not cancel on theta ~ 1).  The
kernel sees the modified deformation gradient (the seed's F_check, Simo et al 1985; in
axisymmetry the 3x3 F):

    F_check = (theta / J)^(1/3) F,   so incrementally   f_check = (theta / (theta_n j))^(1/3) f,

with theta_n the converged theta at the Gauss point (kinematic history
``mixed_volume_ratio``) and j = det f.  Cauchy stress sigma_check = tau_check / theta.
Equations, on Omega_n (S = tau_check / J_n):

    R_u = int (j J_n / theta) S f^{-T} : grad3(v) R^a dV  +  follower pressures
          (= int_{Omega_{n+1}} sigma_check : grad v, the seed's P(sigma_check)),
    R_J = int q (theta - J_n j) R^a dV  +  (alpha_s K / G) PPP(e, q).

The coefficient alpha_s K / G and the sign (theta - J, so that the constraint and the PPP term
are both positive in theta) make this the u-p system in the small-strain elastic limit.
"""

from __future__ import annotations

import ufl

from .base import FieldSpec, KinematicHistory, Requirements
from .kinematics import deformation_gradient
from .terms import FormParts, finish, follower_pressure, internal_work, volume_equation
from .u import DISPLACEMENT, VOLUME_RATIO

DILATATION = FieldSpec("dilatation", (), 1, reference=1.0)
MIXED_VOLUME_RATIO = KinematicHistory("mixed_volume_ratio", 1, (1.0,))


def modified_increment(f, theta, theta_n):
    """f_check = (theta / (theta_n det f))^(1/3) f."""
    return (theta / (theta_n * ufl.det(f))) ** (1.0 / 3.0) * f


def volumetric_kinematics(scene, f):
    """(theta, J_n, theta_n, f_check) of the u-J forms for the increment f."""
    theta = 1.0 + scene.parts["dilatation"]
    J_n = scene.history_functions["volume_ratio"][0]
    theta_n = scene.history_functions["mixed_volume_ratio"][0]
    return theta, J_n, theta_n, modified_increment(f, theta, theta_n)


def displacement_volume_parts(scene) -> FormParts:
    """The ``u-J`` form's pieces (module docstring)."""
    du, v = scene.parts["displacement"], scene.tests["displacement"]
    e, q = scene.parts["dilatation"], scene.tests["dilatation"]
    f = deformation_gradient(du, scene.radius)
    f_invT = ufl.inv(f).T
    j = ufl.det(f)
    theta, J_n, theta_n, f_check = volumetric_kinematics(scene, f)

    def stress_part(S):
        return internal_work(j * J_n / theta * S * f_invT, v, scene)

    rest = follower_pressure(scene, f, v) + volume_equation(scene, e, q, J_n * j)
    return FormParts(f, stress_part, rest, f_check,
                     {"volume_ratio": J_n * j, "mixed_volume_ratio": theta},
                     "mixed_volume_ratio", theta / theta_n)  # fmt: skip


class DisplacementVolumeFormulation:
    """The ``u-J`` formulation."""

    name = "u-J"
    requirements = Requirements(
        unknowns=(DISPLACEMENT, DILATATION), kinematic_history=(VOLUME_RATIO, MIXED_VOLUME_RATIO)
    )
    mean_stress_field = None

    def __init__(self, scene):
        finish(self, scene, displacement_volume_parts(scene))
