"""Every term a formulation declares is in its compiled residual and Jacobian.

The PPP term (``terms.pressure_projection``) is integrated with the degree-2 rule.  A
quadrature Function (one Gauss point per cell) in another term of that rule made FFCx
evaluate the whole degree-2 group at the Gauss point, where PPP vanishes: the hydro forms
lost their stabilisation, and the u-p'-pw Jacobian of the Terzaghi column had two exact null
pressure modes (condition number 8.6e17 after row and column equilibration, 5.4e4 with PPP),
so the Newton path depended on the BLAS kernels of the machine.
"""

from gpfem_fenicsx.compat import dolfinx  # noqa: F401  (import guard first)

import numpy as np
import pytest
import ufl
from dolfinx import fem

from gpfem_fenicsx.case import load_case
from gpfem_fenicsx.formulations.terms import check_quadrature_rules, pressure_projection
from gpfem_fenicsx.simulation import build_problem

#: (case, formulation, {stabilised field: PPP coefficient / (alpha_s K / G) or / (alpha_s / G)})
FORMS = [
    ("verification/cook", "u-p", {"mean_stress": "1/G"}),
    ("verification/cook", "u-J", {"dilatation": "K/G"}),
    ("verification/cook", "u-J-p", {"dilatation": "K/G", "mean_stress": "1/G"}),
    ("verification/terzaghi", "u-J-pw", {"dilatation": "K/G"}),
    ("verification/terzaghi", "u-p'-pw", {"mean_effective_stress": "1/G"}),
]


def _residual(case, form, stabilization, fields):
    """The residual at the initial state with random values of the stabilised fields."""
    scene, formulation, bridge = build_problem(
        load_case(case, [f"formulation={form}", f"stabilization={stabilization}"]).case
    )
    rng = np.random.default_rng(1)
    for name in fields:
        dofs = scene.dof_maps[name]
        scene.solution.x.array[dofs] = 1e-3 * rng.standard_normal(dofs.size)
    bridge.update()
    vector = fem.assemble_vector(fem.form(formulation.residual)).array.copy()
    return scene, vector


@pytest.mark.parametrize("case, form, fields", FORMS, ids=[f[1] for f in FORMS])
def test_ppp_term_is_in_the_compiled_residual(case, form, fields):
    """R(alpha_s = 1) - R(alpha_s = 0) equals the PPP terms assembled alone, to 1e-10.

    Before the fix the difference was exactly 0 for u-J-pw and u-p'-pw.
    """
    scene, stabilised = _residual(case, form, 1.0, fields)
    _, plain = _residual(case, form, 0.0, fields)
    K, G = scene.reference_moduli
    expected = 0
    for name, kind in fields.items():
        coefficient = K / G if kind == "K/G" else 1.0 / G
        expected += pressure_projection(scene.parts[name], scene.tests[name], coefficient, scene)
    ppp = fem.assemble_vector(fem.form(expected)).array
    assert np.abs(ppp).max() > 0.0
    assert np.abs(stabilised - plain - ppp).max() <= 1e-10 * np.abs(ppp).max()


def test_quadrature_function_in_another_rule_is_refused():
    """A history quadrature Function inside a degree-2 integral is a construction error."""
    scene, _, _ = build_problem(load_case("verification/terzaghi", []).case)
    q = scene.tests["pore_pressure"]
    J_n = scene.history_functions["volume_ratio"][0]
    with pytest.raises(ValueError, match="degree-2 integral"):
        check_quadrature_rules(ufl.Form((q * J_n * scene.dx_exact).integrals()), 1)
    cell_value = scene.cell_history("volume_ratio")
    check_quadrature_rules(ufl.Form((q * cell_value[0] * scene.dx_exact).integrals()), 1)
    # the DG0 view follows the history it shares its vector with
    scene.history["volume_ratio"][:] = 1.25
    assert np.all(cell_value.x.array == 1.25)
