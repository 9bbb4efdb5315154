"""The formulations by name: where each is implemented and whether it has a pore pressure.

Imports nothing heavy, so that the case schema validates names against the same table that
``get_formulation`` loads the classes from.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Entry:
    """A formulation's module (in this package), class name, and pore-pressure unknown."""

    module: str
    cls: str
    hydro: bool = False


CATALOGUE: dict[str, Entry] = {
    "u": Entry("u", "DisplacementFormulation"),
    "u-p": Entry("u_p", "DisplacementPressureFormulation"),
    "u-J": Entry("u_j", "DisplacementVolumeFormulation"),
    "u-J-p": Entry("u_j_p", "DisplacementVolumePressureFormulation"),
    "u-pw": Entry("hydro", "DisplacementPorePressureFormulation", hydro=True),
    "u-J-pw": Entry("hydro", "DisplacementVolumePorePressureFormulation", hydro=True),
    "u-p'-pw": Entry("hydro", "DisplacementEffectivePressurePorePressureFormulation", hydro=True),
}
#: every formulation's name, and those with a pore-pressure unknown (they use ``hydraulics``)
NAMES: tuple[str, ...] = tuple(CATALOGUE)
HYDRO_NAMES: tuple[str, ...] = tuple(name for name, e in CATALOGUE.items() if e.hydro)
