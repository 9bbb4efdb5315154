"""Material kernels (pure numpy/numba) and their registry by model name.

The contract (after bleyerj/dolfinx_materials' ``generic.py``): a material declares its
kinematic input (the incremental deformation gradient f, 5 components), its flux (the
Kirchhoff stress tau, 4 components), its internal state (named history variables with sizes
and initial values) and a batched ``update(f, history_n, params, stress, tangent,
history_trial) -> n_failed`` that never touches the converged state.  :func:`bind` turns a
validated material spec into a :class:`Material` with exactly the history its model and
integration need.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import (
    _cache,  # noqa: F401  (first: numba reads its cache folder when a kernel is decorated)
    backward_euler,
    hencky,
    implex,
    sloan,
    tresca,
)
from .elasticity import HENCKY, HOULSBY, invert_elastic_stress
from .layout import (
    EXPLICIT,
    IMPLEX,
    IMPLICIT,
    N_PARAMS,
    P_ALPHA,
    P_CORNER_A,
    P_CORNER_B,
    P_CORNER_SIN3,
    P_DT,
    P_FTOL,
    P_G0,
    P_HARDENING,
    P_INTEGRATION,
    P_KAPPA_STAR,
    P_LAMBDA_STAR,
    P_LAME,
    P_LODE_FIT,
    P_M,
    P_MODEL,
    P_P0,
    P_PC0,
    P_ROUNDING,
    P_SHEAR,
    P_STOL,
    P_SU,
    P_TANGENT,
)  # fmt: skip
from .yield_surfaces import CAM_CLAY, TRESCA, VON_MISES


@dataclass(frozen=True)
class HistoryVariable:
    """A named per-Gauss-point state variable.

    ``kind`` says how it is mapped between meshes: "tensor" (symmetric positive definite,
    (11, 22, 12, 33)), "positive" or "plain" (``particles.transfer.KINDS``).
    """

    name: str
    size: int
    kind: str = "plain"


@dataclass(frozen=True)
class Material:
    """A material model bound to its parameters: what the constitutive bridge needs."""

    name: str
    history: tuple[HistoryVariable, ...]
    kernel: Callable
    parameters: np.ndarray
    initial_row: np.ndarray

    @property
    def history_size(self) -> int:
        """Total history components per Gauss point."""
        return sum(h.size for h in self.history)

    def initial_history(self, n: int) -> np.ndarray:
        """(n, history_size) array holding every variable's initial value."""
        return np.tile(self.initial_row, (n, 1))

    def scalar_state(self, history: np.ndarray) -> dict[str, np.ndarray]:
        """Per-point scalar state for output: each size-1 history variable, and pc for Cam clay."""
        out = {}
        for name, sl in self.history_slices().items():
            if sl.stop - sl.start == 1:
                out[name] = history[:, sl.start]
        if self.name == "cam_clay":
            p = self.parameters
            lam, kap, pc0 = p[P_LAMBDA_STAR], p[P_KAPPA_STAR], p[P_PC0]
            out["preconsolidation_pressure"] = pc0 * np.exp(-history[:, 4] / (lam - kap))
        return out

    def plastic_measure(self, history: np.ndarray) -> np.ndarray | None:
        """Per-point accumulated plastic strain measure (None for an elastic material).

        The accumulated plastic multiplier (von Mises, Tresca; the equivalent plastic
        strain), or |eps_v^p| for Cam clay; its increment between remeshes drives the
        refinement.
        """
        slices = self.history_slices()
        if "accumulated_plastic_multiplier" in slices:
            return history[:, slices["accumulated_plastic_multiplier"].start].copy()
        if "plastic_volumetric_strain" in slices:
            return np.abs(history[:, slices["plastic_volumetric_strain"].start])
        return None

    def restore_admissible(self, history: np.ndarray) -> tuple[int, int]:
        """Bring transferred states with f > 0 back to the yield surface, in place.

        Returns (corrected, uncorrectable) counts (``admissible.return_to_surface``).
        """
        if self.name == "hencky":
            return 0, 0
        from .admissible import return_to_surface

        return return_to_surface(history, self.parameters)

    def history_slices(self) -> dict[str, slice]:
        """Column range of each history variable."""
        out, start = {}, 0
        for h in self.history:
            out[h.name] = slice(start, start + h.size)
            start += h.size
        return out


ELASTIC_LEFT_CAUCHY_GREEN = HistoryVariable("elastic_left_cauchy_green", 4, "tensor")
PLASTIC_MULTIPLIER = HistoryVariable("accumulated_plastic_multiplier", 1)
PLASTIC_VOLUMETRIC_STRAIN = HistoryVariable("plastic_volumetric_strain", 1)
MULTIPLIER_RATE = HistoryVariable("plastic_multiplier_rate", 1)

MODEL_IDS = {"hencky": 0, "von_mises": VON_MISES, "tresca": TRESCA, "cam_clay": CAM_CLAY}
MODELS: tuple[str, ...] = tuple(MODEL_IDS)


def parameter_vector(spec) -> np.ndarray:
    """The kernel parameter vector of a material spec (layout in ``layout``)."""
    p = np.zeros(N_PARAMS)
    p[P_MODEL] = MODEL_IDS[spec.model]
    p[P_DT] = 1.0
    p[P_TANGENT] = 1.0
    if spec.model == "cam_clay":
        p[[P_KAPPA_STAR, P_ALPHA, P_G0, P_P0]] = (spec.kappa_star, spec.alpha, spec.G0, spec.p0)
        p[[P_M, P_LAMBDA_STAR, P_PC0, P_LODE_FIT]] = (
            spec.M, spec.lambda_star, spec.preconsolidation_pressure,
            1.0 if spec.lode == "sheng" else 0.0,
        )  # fmt: skip
    else:
        lame = spec.E * spec.nu / ((1 + spec.nu) * (1 - 2 * spec.nu))
        p[[P_LAME, P_SHEAR]] = (lame, spec.shear_modulus)
        if spec.model != "hencky":
            rounding = getattr(spec, "lode_rounding", 0.0)
            p[[P_SU, P_HARDENING, P_ROUNDING]] = (spec.Su, spec.H, rounding)
            p[[P_CORNER_SIN3, P_CORNER_A, P_CORNER_B]] = tresca.rounding_constants(rounding)
    if spec.model != "hencky":
        p[P_STOL] = spec.tolerance
        p[P_FTOL] = spec.yield_tolerance
        p[P_INTEGRATION] = {"implex": IMPLEX, "implicit": IMPLICIT}.get(spec.integration, EXPLICIT)
    return p


def initial_elastic_strain(spec, params: np.ndarray) -> np.ndarray:
    """Principal elastic log strains (11, 22, 33) whose stress is the initial stress."""
    tau0 = np.asarray(spec.initial_principal_stress, dtype=float)
    law = HOULSBY if spec.model == "cam_clay" else HENCKY
    eps = np.zeros(3)
    if np.any(tau0 != 0.0) or law == HOULSBY:
        if not invert_elastic_stress(law, tau0, params, eps):
            raise ValueError(f"cannot invert the elastic law at the initial stress {tau0}")
    return eps


def bind(spec) -> Material:
    """The material of a validated spec: kernel, parameters, history and its initial row."""
    params = parameter_vector(spec)
    eps0 = initial_elastic_strain(spec, params)
    be0 = np.array([np.exp(2 * eps0[0]), np.exp(2 * eps0[1]), 0.0, np.exp(2 * eps0[2])])
    if spec.model == "hencky":
        return Material("hencky", (ELASTIC_LEFT_CAUCHY_GREEN,), hencky.hencky_update, params, be0)
    internal = PLASTIC_VOLUMETRIC_STRAIN if spec.model == "cam_clay" else PLASTIC_MULTIPLIER
    history = (ELASTIC_LEFT_CAUCHY_GREEN, internal)
    kernel = sloan.elastoplastic_update
    row = np.concatenate([be0, [0.0]])
    if spec.integration == "implex":
        history += (MULTIPLIER_RATE,)
        kernel = implex.implex_update
        row = np.concatenate([row, [0.0]])
    elif spec.integration == "implicit":
        kernel = backward_euler.implicit_update
    return Material(spec.model, history, kernel, params, row)
