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

from .base import FieldSpec, Requirements
from .hydro_terms import gravity_load, mass_balance, pore_pressure_work
from .terms import FormParts, finish
from .u import DISPLACEMENT, VOLUME_RATIO, displacement_parts
from .u_j import DILATATION, MIXED_VOLUME_RATIO, displacement_volume_parts
from .u_p import displacement_pressure_parts

PORE_PRESSURE = FieldSpec("pore_pressure", (), 1)
MEAN_EFFECTIVE_STRESS = FieldSpec("mean_effective_stress", (), 1)


def with_pore_pressure(scene, parts: FormParts) -> FormParts:
    """A one-phase form's pieces plus the pore pressure.

    Adds -pw 1 to the total stress, the mixture's weight and, as the pw row, the
    FPL-stabilised mass balance with the form's own volume change of the step.
    """
    v = scene.tests["displacement"]
    pw, q = scene.parts["pore_pressure"], scene.tests["pore_pressure"]
    f = parts.f
    parts.rest = (parts.rest + pore_pressure_work(scene, f, v, pw) + gravity_load(scene, f, v)
                  + mass_balance(scene, f, parts.volume_change, pw, q))  # fmt: skip
    return parts


class DisplacementPorePressureFormulation:
    """The ``u-pw`` formulation."""

    name = "u-pw"
    requirements = Requirements(
        unknowns=(DISPLACEMENT, PORE_PRESSURE), kinematic_history=(VOLUME_RATIO,)
    )
    mean_stress_field = None

    def __init__(self, scene):
        finish(self, scene, with_pore_pressure(scene, displacement_parts(scene)))


class DisplacementVolumePorePressureFormulation:
    """The ``u-J-pw`` formulation (the default for saturated soil)."""

    name = "u-J-pw"
    requirements = Requirements(
        unknowns=(DISPLACEMENT, DILATATION, PORE_PRESSURE),
        kinematic_history=(VOLUME_RATIO, MIXED_VOLUME_RATIO),
    )
    mean_stress_field = None

    def __init__(self, scene):
        finish(self, scene, with_pore_pressure(scene, displacement_volume_parts(scene)))


class DisplacementEffectivePressurePorePressureFormulation:
    """The ``u-p'-pw`` formulation."""

    name = "u-p'-pw"
    requirements = Requirements(
        unknowns=(DISPLACEMENT, MEAN_EFFECTIVE_STRESS, PORE_PRESSURE),
        kinematic_history=(VOLUME_RATIO,),
    )
    mean_stress_field = "mean_effective_stress"

    def __init__(self, scene):
        parts = displacement_pressure_parts(scene, "mean_effective_stress")
        finish(self, scene, with_pore_pressure(scene, parts))
