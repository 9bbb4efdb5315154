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

from . import elastoplastic, hencky
from .tensors import IDENTITY_SYM
from .yield_surfaces import TRESCA, VON_MISES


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
PLASTIC_MULTIPLIER = HistoryVariable("accumulated_plastic_multiplier", 1, (0.0,))


def _plastic_parameters(model_id: int):
    def parameters(spec) -> np.ndarray:
        theta = getattr(spec, "lode_rounding", 29.8)
        values = [model_id, spec.E, spec.nu, spec.Su, spec.H, theta, spec.tolerance,
                  spec.yield_tolerance]  # fmt: skip
        return np.array(values, dtype=np.float64)

    return parameters


MODELS: dict[str, MaterialModel] = {
    "hencky": MaterialModel(
        name="hencky",
        history=(ELASTIC_LEFT_CAUCHY_GREEN,),
        kernel=hencky.hencky_update,
        parameters=lambda spec: np.array([spec.E, spec.nu], dtype=np.float64),
    ),
    "von_mises": MaterialModel(
        name="von_mises",
        history=(ELASTIC_LEFT_CAUCHY_GREEN, PLASTIC_MULTIPLIER),
        kernel=elastoplastic.elastoplastic_update,
        parameters=_plastic_parameters(VON_MISES),
    ),
    "tresca": MaterialModel(
        name="tresca",
        history=(ELASTIC_LEFT_CAUCHY_GREEN, PLASTIC_MULTIPLIER),
        kernel=elastoplastic.elastoplastic_update,
        parameters=_plastic_parameters(TRESCA),
    ),
}


def get_model(name: str) -> MaterialModel:
    """The registered model ``name``; KeyError lists the valid names."""
    try:
        return MODELS[name]
    except KeyError:
        raise KeyError(f"unknown material model {name!r}; valid: {', '.join(MODELS)}") from None
