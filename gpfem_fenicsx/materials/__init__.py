"""Material kernels (pure numpy/numba) and their registry by model name.

The contract (after bleyerj/dolfinx_materials' ``generic.py``): a material declares its
kinematic input (the incremental deformation gradient f, 5 components), its flux (the
Kirchhoff stress tau, 4 components), its internal state (named history variables with sizes
and initial values) and a batched ``update(f, history_n, params, stress, tangent,
history_trial) -> n_failed`` that never touches the converged state.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import hencky
from .tensors import IDENTITY_SYM


@dataclass(frozen=True)
class HistoryVariable:
    """A named per-Gauss-point state variable."""

    name: str
    size: int
    initial: tuple[float, ...]


@dataclass(frozen=True)
class MaterialModel:
    """What the constitutive bridge needs to know about a material."""

    name: str
    history: tuple[HistoryVariable, ...]
    kernel: Callable
    parameters: Callable  # spec dataclass -> float64 parameter vector

    @property
    def history_size(self) -> int:
        """Total history components per Gauss point."""
        return sum(h.size for h in self.history)

    def initial_history(self, n: int) -> np.ndarray:
        """(n, history_size) array holding every variable's initial value."""
        row = np.concatenate([np.asarray(h.initial, float) for h in self.history])
        return np.tile(row, (n, 1))

    def history_slices(self) -> dict[str, slice]:
        """Column range of each history variable."""
        out, start = {}, 0
        for h in self.history:
            out[h.name] = slice(start, start + h.size)
            start += h.size
        return out


ELASTIC_LEFT_CAUCHY_GREEN = HistoryVariable("elastic_left_cauchy_green", 4, tuple(IDENTITY_SYM))

MODELS: dict[str, MaterialModel] = {
    "hencky": MaterialModel(
        name="hencky",
        history=(ELASTIC_LEFT_CAUCHY_GREEN,),
        kernel=hencky.hencky_update,
        parameters=lambda spec: np.array([spec.E, spec.nu], dtype=np.float64),
    ),
}


def get_model(name: str) -> MaterialModel:
    """The registered model ``name``; KeyError lists the valid names."""
    try:
        return MODELS[name]
    except KeyError:
        raise KeyError(f"unknown material model {name!r}; valid: {', '.join(MODELS)}") from None
