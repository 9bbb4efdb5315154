"""The constitutive bridge: Gauss-point kinematics -> material kernel -> quadrature Functions.

Called inside the SNES residual callback (see dolfinx-external-operator's ``petsc.py`` and
dolfinx_materials' ``NonlinearMaterialProblem``): it evaluates the formulation's kinematic
input f at every Gauss point of the owned and ghost cells (so no scatter is needed), runs the
batched kernel from the *converged* history, and writes

    stress  = tau / J_n          (Kirchhoff stress relative to the last converged state)
    tangent = (d tau / d f) / J_n

The trial history is kept apart; :meth:`commit` makes it the converged state after a
converged step and evaluates the formulation's kinematic history updates (J_{n+1} = J_n det f,
and theta_{n+1} for the u-J forms); a failed step simply discards it.
"""

from __future__ import annotations

from gpfem_fenicsx.compat import dolfinx  # noqa: F401  (import guard first)

import numpy as np

from gpfem_fenicsx.materials.layout import P_DT, P_TANGENT
from gpfem_fenicsx.timing import timed

#: kernels already called in this process (their numba code is loaded)
_LOADED_KERNELS: set[int] = set()


class ConstitutiveBridge:
    """Evaluate the kernel at the Gauss points of a scene."""

    def __init__(self, scene, material, kinematic_input, history_update: dict, compiler,
                 cauchy_divisor: str = "volume_ratio"):  # fmt: skip
        """Bind the kernel to a scene.

        ``history_update`` maps a kinematic history name to the UFL expression of its new
        value; ``compiler`` is the run's ``compiled_forms.FormCompiler``; ``cauchy_divisor``
        names the history variable that turns tau into Cauchy.
        """
        self.scene = scene
        self.material = material
        self.parameters = np.array(material.parameters, dtype=np.float64)
        points = scene.quadrature_points
        self._cells = np.arange(scene.num_cells, dtype=np.int32)
        npts = points.shape[0]
        self._kinematics = compiler.expression("kinematics", kinematic_input, points)
        self._updates = {
            name: (compiler.expression(f"history.{name}", expr, points),
                   np.zeros((scene.num_cells, npts)))
            for name, expr in history_update.items()
        }
        self.cauchy_divisor = cauchy_divisor
        self._f = np.zeros((scene.num_cells, npts, 5))
        n = scene.num_gauss_points
        self.kirchhoff_stress = np.zeros((n, 4))
        self.tangent = np.zeros((n, 4, 5))
        self.history_trial = np.zeros_like(scene.material_history)
        self.failed_points = 0
        self.evaluations = 0

    def set_time_increment(self, dt: float) -> None:
        """Time (load-factor) increment of the step being solved (IMPLEX extrapolation)."""
        self.parameters[P_DT] = dt

    def update(self, tangent: bool = True) -> bool:
        """Kinematics -> kernel -> stress (and tangent); timed as ``kernel``.

        The first call of a kernel in a process also loads its numba code from the cache:
        that call is timed as ``jit`` (reported with the set-up).
        """
        kernel = self.material.kernel
        with timed("kernel" if id(kernel) in _LOADED_KERNELS else "jit"):
            ok = self._update(tangent)
        _LOADED_KERNELS.add(id(kernel))
        return ok

    def _update(self, tangent: bool) -> bool:
        """Kinematics -> kernel -> stress (and tangent) Functions.  False if any point failed.

        ``tangent=False`` (residual evaluations, line searches) skips the plastic points'
        tangent, which costs five replays of their update.
        """
        scene = self.scene
        self.parameters[P_TANGENT] = 1.0 if tangent else 0.0
        self._kinematics.eval(scene.mesh, self._cells, self._f)
        f = self._f.reshape(-1, 5)
        self.failed_points = self.material.kernel(
            f, scene.material_history, self.parameters, self.kirchhoff_stress, self.tangent,
            self.history_trial,
        )  # fmt: skip
        if self.failed_points:  # where (for the step-failure message)
            bad = np.flatnonzero(np.isnan(self.kirchhoff_stress[:, 0]))
            self.failed_at = (int(bad[0]) // self._f.shape[1], f[bad[0]].copy())

        inv_Jn = 1.0 / scene.history["volume_ratio"][:, 0]
        scene.quadrature["stress"].x.array[:] = (self.kirchhoff_stress * inv_Jn[:, None]).ravel()
        if tangent:
            scene.quadrature["tangent"].x.array[:] = (self.tangent * inv_Jn[:, None, None]).ravel()
        self.evaluations += 1
        return self.failed_points == 0

    def residual_update(self) -> bool:
        """Stress only (the SNES residual callback)."""
        return self.update(tangent=False)

    def _evaluate_kinematic_history(self) -> None:
        scene = self.scene
        for expression, buffer in self._updates.values():  # all from the old values first
            expression.eval(scene.mesh, self._cells, buffer)
        for name, (_, buffer) in self._updates.items():
            scene.history[name][:, 0] = buffer.ravel()

    def plastic_increment(self, quantile: float = 0.99) -> float:
        """The plastic measure's increment in the step about to be committed.

        Its ``quantile`` over this rank's Gauss points (0 for an elastic material).
        """
        before = self.material.plastic_measure(self.scene.material_history)
        if before is None or before.size == 0:
            return 0.0
        after = self.material.plastic_measure(self.history_trial)
        return float(np.quantile(after - before, quantile))

    def commit(self) -> None:
        """Accept the trial state of the last evaluation as converged."""
        self._evaluate_kinematic_history()
        self.scene.material_history[:] = self.history_trial

    def sync_kinematic_history(self) -> None:
        """Kinematic history consistent with the nodal fields at zero increment.

        After a remesh the mixed volume ratio theta_n at the Gauss points must equal the
        interpolated nodal theta (else the first step sees a spurious volume change
        (theta / theta_n)^(1/3)); J_n and the material history stay as transferred.
        """
        self._evaluate_kinematic_history()

    def cauchy_stress(self) -> np.ndarray:
        """(n, 4) Cauchy stress of the kernel, tau / J (tau / theta in u-J), after commit."""
        return self.kirchhoff_stress / self.scene.history[self.cauchy_divisor]
