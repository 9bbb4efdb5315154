"""Saturated-soil formulations ``u-pw``, ``u-J-pw`` and ``u-p'-pw`` (P1 for every field).

Each adds the pore pressure pw (a total nodal field, ``pore_pressure``) to a one-phase form:
the momentum balance carries the total stress sigma' - pw 1 (``hydro_terms.pore_pressure_work``)
and the mass balance of the mixture, stabilised by FPL, is the pw row
(``hydro_terms.mass_balance``).  The kernel sees the effective stress.

* ``u-pw``: the ``u`` form; the step's volume change is j = det f.
* ``u-J-pw``: the ``u-J`` form (F_check, PPP on theta); the volume change is the mixed one,
  theta / theta_n, as in the seed's d theta / theta.
* ``u-p'-pw``: the ``u-p`` form with p the mean effective stress (``mean_effective_stress``,
  PPP on it); the volume change is j.
"""

from __future__ import annotations

import ufl

from .base import FieldSpec, Requirements
from .hydro_terms import gravity_load, mass_balance, pore_pressure_work
from .kinematics import deformation_gradient, grad_components
from .terms import (
    deviator,
    follower_pressure,
    internal_work,
    mixed_forms,
    pressure_equation,
    volume_equation,
)
from .u import DISPLACEMENT, VOLUME_RATIO
from .u_j import DILATATION, MIXED_VOLUME_RATIO, volumetric_kinematics

PORE_PRESSURE = FieldSpec("pore_pressure", (), 1)
MEAN_EFFECTIVE_STRESS = FieldSpec("mean_effective_stress", (), 1)


class DisplacementPorePressureFormulation:
    """The ``u-pw`` formulation."""

    name = "u-pw"
    requirements = Requirements(
        unknowns=(DISPLACEMENT, PORE_PRESSURE), kinematic_history=(VOLUME_RATIO,)
    )
    mean_stress_field = None

    def __init__(self, scene):
        self.scene = scene
        du, v = scene.parts["displacement"], scene.tests["displacement"]
        pw, q = scene.parts["pore_pressure"], scene.tests["pore_pressure"]
        f = deformation_gradient(du, scene.radius)
        f_invT = ufl.inv(f).T

        def stress_part(S):
            return internal_work(S * f_invT, v, scene)

        rest = (
            pore_pressure_work(scene, f, v, pw)
            + follower_pressure(scene, f, v)
            + gravity_load(scene, f, v)
            + mass_balance(scene, f, ufl.det(f), pw, q)
        )
        self.residual, self.jacobian = mixed_forms(scene, stress_part, rest, f)
        self.kinematic_input = grad_components(f)
        J_n = scene.history_functions["volume_ratio"][0]
        self.history_update = {"volume_ratio": J_n * ufl.det(f)}
        self.cauchy_divisor = "volume_ratio"


class DisplacementVolumePorePressureFormulation:
    """The ``u-J-pw`` formulation (the default for saturated soil)."""

    name = "u-J-pw"
    requirements = Requirements(
        unknowns=(DISPLACEMENT, DILATATION, PORE_PRESSURE),
        kinematic_history=(VOLUME_RATIO, MIXED_VOLUME_RATIO),
    )
    mean_stress_field = None

    def __init__(self, scene):
        self.scene = scene
        du, v = scene.parts["displacement"], scene.tests["displacement"]
        e, q_e = scene.parts["dilatation"], scene.tests["dilatation"]
        pw, q = scene.parts["pore_pressure"], scene.tests["pore_pressure"]
        f = deformation_gradient(du, scene.radius)
        f_invT = ufl.inv(f).T
        j = ufl.det(f)
        theta, J_n, theta_n, f_check = volumetric_kinematics(scene, f)

        def stress_part(S):
            return internal_work(j * J_n / theta * S * f_invT, v, scene)

        rest = (
            pore_pressure_work(scene, f, v, pw)
            + follower_pressure(scene, f, v)
            + gravity_load(scene, f, v)
            + volume_equation(scene, e, q_e, J_n * j)
            + mass_balance(scene, f, theta / theta_n, pw, q)
        )
        self.residual, self.jacobian = mixed_forms(scene, stress_part, rest, f_check)
        self.kinematic_input = grad_components(f_check)
        self.history_update = {"volume_ratio": J_n * j, "mixed_volume_ratio": theta}
        self.cauchy_divisor = "mixed_volume_ratio"


class DisplacementEffectivePressurePorePressureFormulation:
    """The ``u-p'-pw`` formulation."""

    name = "u-p'-pw"
    requirements = Requirements(
        unknowns=(DISPLACEMENT, MEAN_EFFECTIVE_STRESS, PORE_PRESSURE),
        kinematic_history=(VOLUME_RATIO,),
    )
    mean_stress_field = "mean_effective_stress"

    def __init__(self, scene):
        self.scene = scene
        du, v = scene.parts["displacement"], scene.tests["displacement"]
        p, q_p = scene.parts["mean_effective_stress"], scene.tests["mean_effective_stress"]
        pw, q = scene.parts["pore_pressure"], scene.tests["pore_pressure"]
        K, _ = scene.reference_moduli
        f = deformation_gradient(du, scene.radius)
        f_invT = ufl.inv(f).T
        j = ufl.det(f)
        w = scene.volume_weight

        def stress_part(S):
            return internal_work(deviator(S) * f_invT, v, scene) - (
                q_p * ufl.tr(S) / (3.0 * j * K) * w * scene.dx
            )

        rest = (
            internal_work(j * p * f_invT, v, scene)
            + pore_pressure_work(scene, f, v, pw)
            + follower_pressure(scene, f, v)
            + gravity_load(scene, f, v)
            + pressure_equation(scene, p, q_p)
            + mass_balance(scene, f, j, pw, q)
        )
        self.residual, self.jacobian = mixed_forms(scene, stress_part, rest, f)
        self.kinematic_input = grad_components(f)
        J_n = scene.history_functions["volume_ratio"][0]
        self.history_update = {"volume_ratio": J_n * j}
        self.cauchy_divisor = "volume_ratio"
