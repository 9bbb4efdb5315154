"""Mixed displacement-pressure formulation ``u-p`` (P1-P1) with PPP stabilisation.

Unknowns: displacement increment du and the mean Cauchy stress p (``mean_stress``, Pa,
tension positive; a total field).  The stress in equilibrium is dev(sigma) + p 1 (the seed's
u-p form), pulled back to Omega_n (S = tau / J_n from the kernel, which sees f):

    R_u = int (dev(S) + j p 1) f^{-T} : grad3(v) R^a dV  +  follower pressures,
    R_p = int q (p - tr(S) / (3 j)) / K R^a dV  +  (alpha_s / G) PPP(p, q),

with PPP the Polynomial Pressure Projection of Bochev, Dohrmann & Gunzburger (2006)
(``terms.pressure_projection``).  The pressure row is divided by the reference bulk modulus K
so that it is a volumetric-strain equation, dimensionally consistent with the PPP term and
equal to the u-J equations in the small-strain elastic limit (p = K (theta - 1)).
"""

from __future__ import annotations

import ufl

from .base import FieldSpec, Requirements
from .kinematics import deformation_gradient
from .terms import (
    FormParts,
    deviator,
    finish,
    follower_pressure,
    internal_work,
    pressure_equation,
)
from .u import DISPLACEMENT, VOLUME_RATIO

MEAN_STRESS = FieldSpec("mean_stress", (), 1)


def displacement_pressure_parts(scene, field: str = "mean_stress") -> FormParts:
    """The ``u-p`` form's pieces (module docstring), p the nodal field ``field``."""
    du, v = scene.parts["displacement"], scene.tests["displacement"]
    p, q = scene.parts[field], scene.tests[field]
    K, _ = scene.reference_moduli
    f = deformation_gradient(du, scene.radius)
    f_invT = ufl.inv(f).T
    j = ufl.det(f)
    w = scene.volume_weight

    def stress_part(S):
        return internal_work(deviator(S) * f_invT, v, scene) - (
            q * ufl.tr(S) / (3.0 * j * K) * w * scene.dx
        )

    rest = (
        internal_work(j * p * f_invT, v, scene)
        + follower_pressure(scene, f, v)
        + pressure_equation(scene, p, q)
    )
    J_n = scene.history_functions["volume_ratio"][0]
    return FormParts(f, stress_part, rest, f, {"volume_ratio": J_n * j}, "volume_ratio", j)


class DisplacementPressureFormulation:
    """The ``u-p`` formulation."""

    name = "u-p"
    requirements = Requirements(
        unknowns=(DISPLACEMENT, MEAN_STRESS), kinematic_history=(VOLUME_RATIO,)
    )
    mean_stress_field = "mean_stress"

    def __init__(self, scene):
        finish(self, scene, displacement_pressure_parts(scene))
