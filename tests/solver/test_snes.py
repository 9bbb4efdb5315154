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
    """A Jacobian 1e20 times too stiff makes the update vanish at once (|dx| < stol |x|)
    while |R| is still ~7: reported as a stagnation, a failure (the step is then cut)."""
    _, solver = _solver(1e20)
    report = solver.solve()
    assert report.residual_norm > 1.0
    assert not report.converged
    assert report.reason_name.startswith("STAGNATED")


def test_inversion_limit_keeps_every_cell_above_the_guard_fraction_of_its_area():
    """One triangle (0,0), (1,0), (0,1) (twice its area: 1), guard eta = 0.1: an update
    taking the apex straight down by 2 scales the area by 1 - 2 lambda, so the factor is
    (1 - 0.1) / 2 = 0.45; a rigid translation, or an update that grows the cell, is left
    whole (1); moving the apex along the base's parallel keeps the area (1); a shear of
    the apex and a stretch of the base together give the quadratic's root
    1 + (c1 / c0) l + (c2 / c0) l^2 = 0.1 (checked by evaluating the area there)."""
    import types

    import numpy as np

    from gpfem_fenicsx.epoch import Epoch

    geometry = types.SimpleNamespace(x=np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0],
                                                 [0.0, 1.0, 0.0]]))  # fmt: skip
    fake = types.SimpleNamespace(
        case=types.SimpleNamespace(solver=types.SimpleNamespace(inversion_guard=0.1)),
        scene=types.SimpleNamespace(mesh=types.SimpleNamespace(geometry=geometry)),
        _vertex_nodes=np.array([[0, 1, 2]]),
        _vertex_rows=np.array([[[0, 1], [2, 3], [4, 5]]]),
    )
    x = np.zeros(6)

    def limit(update):  # PETSc's direction y: the update is -y
        return Epoch.inversion_limit(fake, x, -np.asarray(update, dtype=float))

    assert limit([0, 0, 0, 0, 0, -2.0]) == pytest.approx(0.45, rel=1e-12)
    assert limit([0.3, -0.2, 0.3, -0.2, 0.3, -0.2]) == 1.0
    assert limit([0, 0, 0, 0, 0, 5.0]) == 1.0
    assert limit([0, 0, 0, 0, 7.0, 0.0]) == 1.0
    update = np.array([0, 0, -0.5, 0, 3.0, -1.0])
    factor = limit(update)
    assert 0.0 < factor < 1.0
    p = geometry.x[:, :2] + factor * update.reshape(3, 2)
    a, b = p[1] - p[0], p[2] - p[0]
    assert a[0] * b[1] - a[1] * b[0] == pytest.approx(0.1, rel=1e-9)


def test_inversion_guard_outside_0_1_is_named():
    from gpfem_fenicsx.case import CaseError
    from gpfem_fenicsx.case.schema import SolverSpec

    SolverSpec(inversion_guard=0.1).validate()
    with pytest.raises(CaseError, match=r"solver\.inversion_guard"):
        SolverSpec(inversion_guard=1.5).validate()
