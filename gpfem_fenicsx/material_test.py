"""Gauss-point driver: one material point along a prescribed laboratory path.

The point is driven by its total deformation gradient F (log strains, compression positive
for the controlling variable) or by mixed control, with the same kernels and history as in
the solver.  Paths (x = horizontal / radial, y = vertical / axial, z = out of plane / hoop):

* ``isotropic``: F = exp(-eps_v/3) 1, control eps_v = -ln J;
* ``oedometer``: F = diag(1, exp(-eps_a), 1), control eps_a;
* ``undrained_triaxial``: constant volume, F = diag(exp(eps_a/2), exp(-eps_a), exp(eps_a/2));
* ``drained_triaxial``: F = diag(r, exp(-eps_a), r) with r found by Newton (using the
  kernel's tangent) so that the lateral Cauchy stress stays at its initial value (constant
  cell pressure);
* ``simple_shear``: F = [[1, gamma], [0, 1]] (plane strain), control gamma.

Each path is a list of targets of the control variable (for example ``[0.2, 0.1]`` loads to
0.2 and unloads to 0.1), each reached in ``steps`` equal steps.  Outputs per step (Cauchy
stress; compression-positive invariants): p' = -tr(sigma)/3, its Kirchhoff measure J p' (the
one Cam clay's laws are written on: ``compression_slopes``), q = sqrt(3 J2), eps_v = -ln J,
eps_q = sqrt(2/3 |dev ln V|^2), the stress components (tension positive), the history's
internal variable, pc for Cam clay, and the yield function of the committed state relative to
its tolerance scale (``yield_ratio``, the drift).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gpfem_fenicsx.materials import Material, bind
from gpfem_fenicsx.materials.elasticity import elastic_stress
from gpfem_fenicsx.materials.layout import P_DT, P_MODEL
from gpfem_fenicsx.materials.sloan import elastic_law
from gpfem_fenicsx.materials.yield_surfaces import (
    CAM_CLAY,
    preconsolidation,
    yield_function,
    yield_scale,
)  # fmt: skip

PATHS: tuple[str, ...] = (
    "isotropic", "oedometer", "undrained_triaxial", "drained_triaxial", "simple_shear",
)  # fmt: skip
CONTROL = {
    "isotropic": "eps_v", "oedometer": "eps_a", "undrained_triaxial": "eps_a",
    "drained_triaxial": "eps_a", "simple_shear": "gamma",
}  # fmt: skip


class MaterialTestError(ValueError):
    """The point could not follow the path (kernel failure or mixed control diverged).

    ``partial`` holds the columns of the steps completed before the failure.
    """

    def __init__(self, message: str, partial: dict[str, np.ndarray] | None = None):
        super().__init__(message)
        self.partial = partial or {}


def _increment(path: str, d: float, lateral: float = 1.0) -> np.ndarray:
    """Incremental f (11, 12, 21, 22, 33) for a change d of the control variable."""
    if path == "isotropic":
        s = math.exp(-d / 3.0)
        return np.array([s, 0.0, 0.0, s, s])
    if path == "oedometer":
        return np.array([1.0, 0.0, 0.0, math.exp(-d), 1.0])
    if path == "undrained_triaxial":
        r = math.exp(0.5 * d)
        return np.array([r, 0.0, 0.0, math.exp(-d), r])
    if path == "drained_triaxial":
        return np.array([lateral, 0.0, 0.0, math.exp(-d), lateral])
    if path == "simple_shear":
        return np.array([1.0, d, 0.0, 1.0, 1.0])
    raise ValueError(f"unknown path {path!r}; valid: {', '.join(PATHS)}")


def _compose(f: np.ndarray, F: np.ndarray) -> np.ndarray:
    """F F in the reduced (11, 12, 21, 22, 33) storage."""
    a = np.array([[f[0], f[1]], [f[2], f[3]]]) @ np.array([[F[0], F[1]], [F[2], F[3]]])
    return np.array([a[0, 0], a[0, 1], a[1, 0], a[1, 1], f[4] * F[4]])


@dataclass
class _Point:
    material: Material
    params: np.ndarray
    history: np.ndarray
    stress: np.ndarray
    tangent: np.ndarray
    trial: np.ndarray

    @classmethod
    def of(cls, spec) -> _Point:
        """A point of material ``spec`` in its initial state."""
        material = bind(spec)
        n = material.history_size
        return cls(material, material.parameters.copy(), material.initial_history(1),
                   np.zeros((1, 4)), np.zeros((1, 4, 5)), np.zeros((1, n)))  # fmt: skip

    def evaluate(self, f: np.ndarray) -> None:
        bad = self.material.kernel(
            f[None, :], self.history, self.params, self.stress, self.tangent, self.trial
        )
        if bad:
            raise MaterialTestError("the material kernel failed (inverted or too many substeps)")


def _invariants(F: np.ndarray, tau: np.ndarray) -> dict[str, float]:
    J = (F[0] * F[3] - F[1] * F[2]) * F[4]
    sigma = tau / J
    mean = (sigma[0] + sigma[1] + sigma[3]) / 3.0
    s = np.array([sigma[0] - mean, sigma[1] - mean, sigma[3] - mean])
    J2 = 0.5 * (s @ s) + sigma[2] ** 2
    B = np.array([[F[0], F[1]], [F[2], F[3]]])
    w = np.linalg.eigvalsh(B @ B.T)
    log_v = np.array([0.5 * math.log(w[0]), 0.5 * math.log(w[1]), math.log(F[4])])
    dev = log_v - log_v.mean()
    return {
        "p": -mean,
        "p_kirchhoff": -mean * J,
        "q": math.sqrt(3.0 * J2),
        "eps_v": -math.log(J),
        "eps_q": math.sqrt(2.0 / 3.0 * (dev @ dev)),
        "sigma_xx": sigma[0],
        "sigma_yy": sigma[1],
        "sigma_xy": sigma[2],
        "sigma_zz": sigma[3],
    }


def _yield_ratio(history_row: np.ndarray, params: np.ndarray) -> float:
    """F / scale at the committed state (Kirchhoff stress of b^e)."""
    model = int(params[P_MODEL])
    if model == 0:
        return float("nan")
    b = history_row[:4]
    w = np.linalg.eigvalsh(np.array([[b[0], b[2]], [b[2], b[1]]]))
    eps = np.array([0.5 * math.log(w[0]), 0.5 * math.log(w[1]), 0.5 * math.log(b[3])])
    tau = np.empty(3)
    grad = np.empty(3)
    elastic_stress(elastic_law(model), eps, params, tau)
    f, _, _ = yield_function(model, tau, history_row[4], params, grad)
    return float(f / yield_scale(model, history_row[4], params))


def run_material_test(spec, path: str, targets: list[float], steps: int) -> dict[str, np.ndarray]:
    """Drive one point of material ``spec`` along ``path``; columns of the result table.

    Args:
        spec: a validated material spec (``case.schema``), its initial stress included.
        path: one of :data:`PATHS`.
        targets: successive values of the control variable (see :data:`CONTROL`).
        steps: equal steps per segment.
    """
    if path not in PATHS:
        raise ValueError(f"unknown path {path!r}; valid: {', '.join(PATHS)}")
    if steps < 1:
        raise ValueError("steps must be >= 1")
    point = _Point.of(spec)
    F = np.array([1.0, 0.0, 0.0, 1.0, 1.0])
    point.evaluate(F.copy())
    lateral_target = point.stress[0, 0]
    table = _Table(point, CONTROL[path])
    table.record(0.0, F)
    control = 0.0
    for target in targets:
        d = (target - control) / steps
        point.params[P_DT] = 1.0 / steps
        for _ in range(steps):
            try:
                lateral = 1.0
                if path == "drained_triaxial":
                    lateral = _lateral_stretch(point, F, d, lateral_target)
                f = _increment(path, d, lateral)
                point.evaluate(f)
            except MaterialTestError as err:
                raise MaterialTestError(
                    f"{err} at {CONTROL[path]} = {control:.6g}", table.columns()
                ) from None
            F = _compose(f, F)
            point.history[:] = point.trial
            control += d
            table.record(control, F)
    return table.columns()


def run_deformation_history(spec, gradients: np.ndarray) -> dict[str, np.ndarray]:
    """Drive one point through prescribed total deformation gradients F_1, ..., F_n.

    ``gradients`` is (n, 5) in the reduced (11, 12, 21, 22, 33) storage, F_0 = 1; each step
    applies f = F_k F_{k-1}^-1.  Columns as :func:`run_material_test`, with ``step``.
    """
    gradients = np.atleast_2d(np.asarray(gradients, dtype=float))
    if gradients.shape[1] != 5:
        raise ValueError(f"gradients must be (n, 5), got {gradients.shape}")
    point = _Point.of(spec)
    F = np.array([1.0, 0.0, 0.0, 1.0, 1.0])
    point.evaluate(F.copy())
    table = _Table(point, "step")
    table.record(0.0, F)
    point.params[P_DT] = 1.0 / len(gradients)
    for k, G in enumerate(gradients, start=1):
        B = np.array([[F[0], F[1]], [F[2], F[3]]])
        a = np.array([[G[0], G[1]], [G[2], G[3]]]) @ np.linalg.inv(B)
        f = np.array([a[0, 0], a[0, 1], a[1, 0], a[1, 1], G[4] / F[4]])
        try:
            point.evaluate(f)
        except MaterialTestError as err:
            raise MaterialTestError(f"{err} at step {k}", table.columns()) from None
        F = G.copy()
        point.history[:] = point.trial
        table.record(float(k), F)
    return table.columns()


class _Table:
    """Rows of invariants and history of the committed states."""

    def __init__(self, point: _Point, control: str):
        self.point = point
        self.control = control
        material = point.material
        self.slices = material.history_slices()
        self.internal = material.history[1].name if len(material.history) > 1 else None
        self.cam_clay = int(point.params[P_MODEL]) == CAM_CLAY
        self.rows: list[dict[str, float]] = []

    def record(self, control: float, F: np.ndarray) -> None:
        point = self.point
        row = {self.control: control, **_invariants(F, point.stress[0])}
        if self.internal is not None:
            row[self.internal] = float(point.history[0, self.slices[self.internal]][0])
            row["yield_ratio"] = _yield_ratio(point.history[0], point.params)
        if self.cam_clay:
            row["pc"] = float(preconsolidation(point.history[0, 4], point.params))
        self.rows.append(row)

    def columns(self) -> dict[str, np.ndarray]:
        return {k: np.array([r[k] for r in self.rows]) for k in self.rows[0]}


def _lateral_stretch(point: _Point, F: np.ndarray, d: float, tau_target_n: float) -> float:
    """Newton on r = f11 = f33 so that the lateral Cauchy stress equals its initial value."""
    J_n = (F[0] * F[3] - F[1] * F[2]) * F[4]
    sigma_target = tau_target_n  # initial J = 1: Kirchhoff = Cauchy
    a = math.exp(-d)
    r = math.exp(0.5 * d)
    for _ in range(50):
        f = _increment("drained_triaxial", d, r)
        point.evaluate(f)
        J = J_n * r * r * a
        sigma = point.stress[0, 0] / J
        res = sigma - sigma_target
        if abs(res) <= 1e-11 * max(abs(sigma_target), 1.0):
            return r
        dtau = point.tangent[0, 0, 0] + point.tangent[0, 0, 4]
        dsigma = dtau / J - sigma * 2.0 / r
        r -= res / dsigma
    raise MaterialTestError("drained triaxial: the lateral stress control did not converge")


def compression_slopes(columns: dict, steps: int) -> tuple[float, float]:
    """D eps_v / d ln(J p') and d eps_v / d ln p' over the last ``steps`` steps.

    Modified Cam clay's laws are written on the Kirchhoff mean effective stress J p': an
    elastic unloading has d eps_v = kappa* d ln(J p') and the normal compression line
    d eps_v = lambda* d ln(J p').  Against the Cauchy p' the same slopes are
    kappa* / (1 + kappa*) and lambda* / (1 + lambda*) (since ln p' = ln(J p') + eps_v): 9 %
    less for lambda* = 0.1.  Returns (the laws' measure, the Cauchy measure).
    """
    eps = np.asarray(columns["eps_v"])[-(steps + 1):]
    kirchhoff = np.log(np.asarray(columns["p_kirchhoff"])[-(steps + 1):])
    cauchy = np.log(np.asarray(columns["p"])[-(steps + 1):])
    return (float(np.polyfit(kirchhoff, eps, 1)[0]), float(np.polyfit(cauchy, eps, 1)[0]))
