"""PETSc SNES wrapper: kernel inside the residual callback, convergence reason -> report.

The residual callback runs the constitutive update before assembling, so the Jacobian
(assembled after the residual by ``newtonls``, line search included) uses the tangent of the
last residual evaluation.  Dirichlet rows are scaled by a stiffness ``k`` so that they have
force units like the rest of the residual (rows k (x - g), diagonal k).  Every solve ends
by the per-block test of ``convergence.BlockConvergence``, which replaces PETSc's norm tests.
A kernel failure (inverted element) sets the residual to NaN: SNES stops with
DIVERGED_FNORM_NAN (or backtracks under ``bt``) and the step controller cuts the step.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

from gpfem_fenicsx.compat import MPI, PETSc

import dolfinx.fem.petsc as fem_petsc
import numpy as np
from dolfinx import fem

from gpfem_fenicsx.solver.convergence import BlockCheck, BlockConvergence
from gpfem_fenicsx.timing import timed

_prefix_counter = itertools.count()


@dataclass
class SolveReport:
    """Outcome of one nonlinear solve."""

    converged: bool
    reason: int
    iterations: int
    residual_evaluations: int
    residual_norm: float
    reason_name: str
    #: max of |R_b| / S_b over the blocks above their round-off floor at the last iterate
    relative_residual: float = float("nan")
    #: the last per-block test (norms, scales, tolerances), or None
    blocks: BlockCheck | None = None


def _reason_name(reason: int) -> str:
    for name, value in vars(PETSc.SNES.ConvergedReason).items():
        if isinstance(value, int) and value == reason and not name.startswith("_"):
            return name
    return str(reason)


def petsc_options(spec, atol: float) -> dict:
    """SNES/KSP options for a :class:`~gpfem_fenicsx.case.schema.SolverSpec`."""
    options = {
        "snes_type": "newtonls",
        "snes_linesearch_type": spec.line_search,
        "snes_rtol": spec.rtol,
        "snes_atol": atol,
        "snes_stol": 1e-14,
        "snes_max_it": spec.max_iterations,
        "snes_divergence_tolerance": -1,
        "ksp_type": "preonly",
        "pc_type": "lu",
        "pc_factor_mat_solver_type": spec.linear_solver,
        # MUMPS: 100 % extra workspace.  The mixed forms' scalar rows are many orders of
        # magnitude smaller than the momentum rows; the delayed pivots overflowed the
        # default estimate (INFOG(1) = -9 on Cook's membrane, u-J-p).
        "mat_mumps_icntl_14": 100,
        # MUMPS: three steps of iterative refinement.  On an AMD EPYC (Zen 3) machine the
        # factorisation of the hydro-mechanical blocks was inaccurate enough to stall Newton
        # (Mandel u-J-pw: |R| ~ 5 after 4e-3; Cam clay u-p'-pw with K_w = 1e12: a vanishing
        # update at |R| ~ 1e20) where SuperLU_DIST converged quadratically; the refinement
        # restores it at the cost of a few extra triangular solves per Newton iteration.
        "mat_mumps_icntl_10": -3,
    }
    if spec.linear_solver == "gamg":  # displacement-only systems (checked by the schema)
        for key in ("pc_factor_mat_solver_type", "mat_mumps_icntl_14", "mat_mumps_icntl_10"):
            del options[key]
        options.update({"ksp_type": "gmres", "ksp_rtol": spec.linear_rtol,
                        "ksp_max_it": 400, "ksp_gmres_restart": 100, "pc_type": "gamg",
                        "pc_gamg_type": "agg", "pc_gamg_agg_nsmooths": 1,
                        "pc_gamg_threshold": 0.01, "mg_levels_ksp_type": "chebyshev",
                        "mg_levels_pc_type": "jacobi"})  # fmt: skip
    if getattr(spec, "monitor", False):
        options["snes_monitor"] = ""
    return options


def rigid_body_modes(V) -> PETSc.NullSpace:
    """Near null space of 2-D elasticity on a blocked P1 space: two translations, a rotation.

    The vectors (1, 0), (0, 1) and (-y, x) at the dofs, orthonormalised (modified
    Gram-Schmidt with global dot products), as GAMG's smoothed aggregation needs them.
    """
    owned = V.dofmap.index_map.size_local
    x = V.tabulate_dof_coordinates()[:owned]
    vectors = [fem_petsc.create_vector(V) for _ in range(3)]
    modes = np.zeros((3, owned, 2))
    modes[0, :, 0] = 1.0
    modes[1, :, 1] = 1.0
    modes[2, :, 0], modes[2, :, 1] = -x[:, 1], x[:, 0]
    for k, vec in enumerate(vectors):
        with vec.localForm() as local:
            local.set(0.0)
        vec.array[: 2 * owned] = modes[k].ravel()
        for previous in vectors[:k]:
            vec.axpy(-vec.dot(previous), previous)
        vec.normalize()
    return PETSc.NullSpace().create(vectors=vectors, comm=V.mesh.comm)


class NonlinearSolver:
    """Newton's method on compiled residual/Jacobian forms with a pre-residual hook."""

    def __init__(
        self,
        residual: fem.Form,
        jacobian: fem.Form,
        unknown: fem.Function,
        bcs: list,
        before_residual: Callable[[], bool],
        options: dict,
        dirichlet_stiffness: float = 1.0,
        contact=None,
        before_jacobian: Callable[[], bool] | None = None,
        convergence: BlockConvergence | None = None,
    ):
        self.residual = residual
        self.jacobian = jacobian
        self.u = unknown
        self.bcs = bcs
        self.before_residual = before_residual
        #: called at the iterate before the Jacobian is assembled (the kernel's tangent)
        self.before_jacobian = before_jacobian
        self.k = float(dirichlet_stiffness)
        #: nodal terms added after assembly (``contact.nodal.NodalContact``), or None
        self.contact = contact
        #: owned entries subtracted from the residual (equilibrium relaxation), or None
        self.residual_offset = None
        V = unknown.function_space
        self.A = fem_petsc.create_matrix(jacobian)
        self.b = fem_petsc.create_vector(V)
        self.x = fem_petsc.create_vector(V)
        self.snes = PETSc.SNES().create(V.mesh.comm)
        prefix = f"gpfem{next(_prefix_counter)}_"
        self.snes.setOptionsPrefix(prefix)
        opts = PETSc.Options()
        for key, value in options.items():
            opts[f"{prefix}{key}"] = value
        self.snes.setFromOptions()
        # kept until destroy(): factorization options (MUMPS ICNTL) are read at PCSetUp
        self._option_keys = [f"{prefix}{key}" for key in options]
        self._near_nullspace = None
        if options.get("pc_type") == "gamg":
            self._near_nullspace = rigid_body_modes(V)
            self.A.setNearNullSpace(self._near_nullspace)
        if convergence is None:  # one block, absolute tolerance (scale 1)
            owned = self.b.getLocalSize()
            convergence = BlockConvergence(
                {"unknown": np.arange(owned)}, options.get("snes_rtol", 1e-9),
                options.get("snes_atol", 0.0), options.get("snes_stol", 1e-14),
                options.get("snes_max_it", 50), V.mesh.comm,
            )  # fmt: skip
        #: the per-block test (``convergence.BlockConvergence``) that ends every solve
        self.convergence = convergence
        self.snes.setConvergenceTest(convergence)
        self.snes.setFunction(self._residual, self.b)
        self.snes.setJacobian(self._jacobian, self.A)
        self._evaluations = 0

    def set_direction_limit(self, limit: Callable[[np.ndarray, np.ndarray], float]) -> None:
        """Shorten every Newton search direction by ``limit`` before the line search.

        ``limit(x_local, y_local)`` gets the iterate and the direction (local + ghost
        values; PETSc's update is x - lambda y) and returns the factor in (0, 1] to scale y
        by; the smallest factor over the ranks is used (SNESLineSearchSetPreCheck).
        """
        comm = self.snes.getComm().tompi4py()

        def precheck(x, y, *_args):
            for v in (x, y):
                v.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
            with x.localForm() as xl, y.localForm() as yl:
                factor = float(limit(xl.array_r, yl.array_r))
            factor = comm.allreduce(factor, op=MPI.MIN)
            if factor < 1.0:
                y.scale(factor)

        self.snes.setLineSearchPreCheck(precheck)

    def _residual(self, _snes, x, b) -> None:
        with timed("residual_callback"):
            self._assemble_residual(x, b)

    def _assemble_residual(self, x, b) -> None:
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        fem_petsc.assign(x, self.u)
        ok = self.before_residual()
        self._evaluations += 1
        with b.localForm() as local:
            local.set(0.0)
        fem_petsc.assemble_vector(b, self.residual)
        fem_petsc.apply_lifting(b, [self.jacobian], bcs=[self.bcs], x0=[x], alpha=-1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        extra = []
        if self.contact is not None:
            with x.localForm() as xl, b.localForm() as bl:
                force = np.zeros_like(bl.array)
                self.contact.add_residual(xl.array_r, force)
                bl.array[:] += force
            extra.append(force)
        if self.residual_offset is not None:
            owned = self.residual_offset.size
            b.array[:owned] -= self.residual_offset
            extra.append(self.residual_offset)
        self.convergence.extra_terms = extra
        fem_petsc.set_bc(b, self.bcs, x0=x, alpha=-self.k)
        if not ok:
            b.set(np.nan)
        b.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)

    def _jacobian(self, _snes, x, A, _P) -> None:
        with timed("jacobian_callback"):
            self._assemble_jacobian(x, A)

    def _assemble_jacobian(self, x, A) -> None:
        if self.before_jacobian is not None:
            x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
            fem_petsc.assign(x, self.u)
            self.before_jacobian()
        A.zeroEntries()
        fem_petsc.assemble_matrix(A, self.jacobian, self.bcs, diag=self.k)
        A.assemble()
        if self.contact is not None:
            with x.localForm() as xl:
                self.contact.add_jacobian(A, xl.array_r)
        self.convergence.observe_jacobian(A)

    def solve(self) -> SolveReport:
        """Newton from the current value of ``u``; ``u`` holds the last iterate afterwards."""
        self._evaluations = 0
        self.convergence.reset()
        fem_petsc.assign(self.u, self.x)
        with timed("snes"):
            self.snes.solve(None, self.x)
        self.x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        fem_petsc.assign(self.x, self.u)
        reason = self.snes.getConvergedReason()
        norm = float(self.snes.getFunctionNorm())
        check = self.convergence.last
        accepted = reason > 0 and np.isfinite(norm) and check is not None and check.met
        name = _reason_name(reason)
        if self.convergence.stagnated:
            name = f"STAGNATED (vanishing update with |R| = {norm:.3g})"
        return SolveReport(
            converged=bool(accepted),
            reason=reason,
            iterations=self.snes.getIterationNumber(),
            residual_evaluations=self._evaluations,
            residual_norm=norm,
            reason_name=name,
            relative_residual=check.relative if check is not None else float("nan"),
            blocks=check,
        )

    def residual_at_current(self) -> np.ndarray:
        """Owned entries of the residual (contact, Dirichlet rows) at the current unknown."""
        fem_petsc.assign(self.u, self.x)
        saved, self.residual_offset = self.residual_offset, None
        self._assemble_residual(self.x, self.b)
        self.residual_offset = saved
        return self.b.array_r.copy()

    def internal_force(self) -> PETSc.Vec:
        """Assembled residual without boundary conditions: nodal reactions on Dirichlet dofs."""
        vec = fem_petsc.assemble_vector(self.residual)
        vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        return vec

    def destroy(self) -> None:
        """Free the PETSc objects."""
        for obj in (self.snes, self.A, self.b, self.x):
            obj.destroy()
        if self._near_nullspace is not None:
            self._near_nullspace.destroy()
        opts = PETSc.Options()
        for key in self._option_keys:
            if opts.hasName(key):
                del opts[key]
