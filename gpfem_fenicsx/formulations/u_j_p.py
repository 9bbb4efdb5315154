"""Three-field formulation ``u-J-p`` (P1-P1-P1) with PPP on both scalar equations.

The seed's u-theta-p form (Simo et al 1985; Zienkiewicz et al 2006): unknowns du, the
``dilatation`` e = theta - 1 and the ``mean_stress`` p.  The kernel sees f_check as in u-J;
the stress in equilibrium is (dev(sigma_check) + (J/theta) p 1) theta / J, i.e. Kirchhoff
dev(tau_check) + J p 1.  On Omega_n, with S = tau_check / J_n:

    R_u = int (dev(S) + j p 1) f^{-T} : grad3(v) R^a dV  +  follower pressures,
    R_J = int q_J (theta - J_n j) R^a dV  +  (alpha_s K / G) PPP(e, q_J),
    R_p = int q_p (p - J_n tr(S) / (3 theta)) / K R^a dV  +  (alpha_s / G) PPP(p, q_p),

(tr(sigma_check) / 3 = tr(tau_check) / (3 theta)); scalings as in u-p and u-J.
"""

from __future__ import annotations

import ufl

from .base import Requirements
from .kinematics import deformation_gradient, grad_components
from .terms import (
    deviator,
    follower_pressure,
    internal_work,
    mixed_forms,
    pressure_equation,
    volume_equation,
)  # fmt: skip
from .u import DISPLACEMENT, VOLUME_RATIO
from .u_j import DILATATION, MIXED_VOLUME_RATIO, volumetric_kinematics
from .u_p import MEAN_STRESS


class DisplacementVolumePressureFormulation:
    """The ``u-J-p`` formulation."""

    name = "u-J-p"
    requirements = Requirements(
        unknowns=(DISPLACEMENT, DILATATION, MEAN_STRESS),
        kinematic_history=(VOLUME_RATIO, MIXED_VOLUME_RATIO),
    )
    mean_stress_field = "mean_stress"

    def __init__(self, scene):
        self.scene = scene
        du, v = scene.parts["displacement"], scene.tests["displacement"]
        e, qj = scene.parts["dilatation"], scene.tests["dilatation"]
        p, qp = scene.parts["mean_stress"], scene.tests["mean_stress"]
        K, _ = scene.reference_moduli
        f = deformation_gradient(du, scene.radius)
        f_invT = ufl.inv(f).T
        j = ufl.det(f)
        theta, J_n, _, f_check = volumetric_kinematics(scene, f)
        w = scene.volume_weight

        def stress_part(S):
            return internal_work(deviator(S) * f_invT, v, scene) - (
                qp * J_n * ufl.tr(S) / (3.0 * theta * K) * w * scene.dx
            )

        rest = (
            internal_work(j * p * f_invT, v, scene)
            + follower_pressure(scene, f, v)
            + volume_equation(scene, e, qj, J_n * j)
            + pressure_equation(scene, p, qp)
        )
        self.residual, self.jacobian = mixed_forms(scene, stress_part, rest, f_check)
        self.kinematic_input = grad_components(f_check)
        self.history_update = {"volume_ratio": J_n * j, "mixed_volume_ratio": theta}
        self.cauchy_divisor = "mixed_volume_ratio"
