"""The SNES wrapper's convergence verdict on small problems with known Newton behaviour."""

from gpfem_fenicsx.compat import MPI, dolfinx  # noqa: F401  (import guard first)

import pytest
import ufl
from dolfinx import fem, mesh

from gpfem_fenicsx.solver.snes import NonlinearSolver

OPTIONS = {"snes_type": "newtonls", "snes_linesearch_type": "basic", "snes_rtol": 1e-9,
           "snes_atol": 1e-12, "snes_stol": 1e-14, "snes_max_it": 10,
           "ksp_type": "preonly", "pc_type": "lu"}  # fmt: skip


def _solver(jacobian_scale: float):
    """Residual R(u) = int (u^3 - 8) v dx, exact root u = 2, with the Jacobian scaled."""
    domain = mesh.create_unit_interval(MPI.COMM_WORLD, 8)
    V = fem.functionspace(domain, ("Lagrange", 1))
    u, v, du = fem.Function(V), ufl.TestFunction(V), ufl.TrialFunction(V)
    u.x.array[:] = 1.0
    residual = fem.form((u**3 - 8.0) * v * ufl.dx)
    jacobian = fem.form(jacobian_scale * 3.0 * u**2 * du * v * ufl.dx)
    return u, NonlinearSolver(residual, jacobian, u, [], lambda: True, dict(OPTIONS))


def test_newton_converges_quadratically_to_the_root():
    u, solver = _solver(1.0)
    report = solver.solve()
    assert report.converged and report.iterations <= 7
    assert u.x.array == pytest.approx(2.0, rel=1e-9)


def test_a_stagnated_newton_far_from_the_tolerance_is_not_converged():
    """A Jacobian 1e20 times too stiff makes the update vanish at once: PETSc stops with
    CONVERGED_SNORM_RELATIVE at the first iteration while |R| is still ~7, which must be
    reported as a failure (the step is then cut), not as a converged step."""
    _, solver = _solver(1e20)
    report = solver.solve()
    assert report.reason > 0  # PETSc's own verdict: the step norm test
    assert report.residual_norm > 1.0
    assert not report.converged
    assert report.reason_name.startswith("STAGNATED")
