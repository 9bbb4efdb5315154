"""Cylindrical cavity expanded to twice its radius in Tresca soil (large strain, exact).

Objective: the finite-strain elastoplastic core (Hencky elasticity, F = Fe Fp, Tresca) against
an exact large-strain solution, with the elastic-plastic boundary inside the domain; the
reference problem of pressuremeter and pile-installation analyses.
Model: plane strain (eps_z = 0) and cylindrical symmetry, so one radial slice suffices: the
axisymmetric wall a0 <= R <= b0 (a0 = 1, b0 = 20 a0) one cell thick with u_z = 0 on both
faces, structured crossed triangles of size a0 / ``cells_per_radius``; the bore displaced
to a = expansion * a0 (2) in ``loading.steps`` steps, outer face free.  Tresca with
G / Su = 100 (Su = 1 Pa), nu = 0.49999 (nearly incompressible: the reference assumes J = 1;
the volume change, p / K ~ 1e-6, bounds its accuracy), formulation ``u-J`` by default.
Reference (``analytical.tresca_cavity_expansion``, derived in its docstring): p(a) =
int s(eps) / (exp(2 eps) - 1) d eps with s = min(4 G eps, 2 Su) over the hoop log strain
eps = ln(r/R) between the outer and inner faces; 4.5742 Su at a/a0 = 2, with the plastic
radius at 17.4 a0.
Check: inner Cauchy pressure p = reaction / (a h) per radian.
"""

from gpfem_fenicsx.analytical import tresca_cavity_expansion
from gpfem_fenicsx.case import Case, Dirichlet, Loading, MeshSpec, OutputSpec, Rectangle
from gpfem_fenicsx.case.errors import CaseError
from gpfem_fenicsx.case.schema import Tresca

A0, B0 = 1.0, 20.0
SU, IR, NU = 1.0, 100.0, 0.49999


#: keys this case derives other quantities from when it builds the case: --set refuses them
FIXED_KEYS = {
    "material.nu": "its closed-form answer (an incompressible solid)",
    "material.H": "its closed-form answer (perfect plasticity, H = 0)",
}


def case(cells_per_radius: float = 20.0) -> Case:
    """The slice meshed with ``cells_per_radius`` columns per a0."""
    if not 2 <= cells_per_radius <= 2000:
        raise CaseError(
            "parameters.cells_per_radius", f"must be in [2, 2000], got {cells_per_radius:g}"
        )
    size = A0 / cells_per_radius
    return Case(
        name="cavity_expansion",
        description="Tresca cylindrical cavity expanded to a/a0 = 2 (exact large-strain)",
        analysis="axisymmetric",
        formulation="u-J",
        geometry=Rectangle(x0=A0, width=B0 - A0, height=size),
        mesh=MeshSpec(size=size, diagonal="crossed"),
        material=Tresca(E=2.0 * (1.0 + NU) * IR * SU, nu=NU, Su=SU),
        loading=Loading(
            steps=40,
            dirichlet=(
                Dirichlet("bottom", 1, "0"),
                Dirichlet("top", 1, "0"),
                Dirichlet("left", 0, "(expansion - 1) * x * t"),
            ),
        ),
        output=OutputSpec(reactions=("left",), probes=("left", "right")),
        parameters={"expansion": 2.0},
    )


def reference(case: Case, history: list[dict]) -> dict:
    g, m = case.geometry, case.material
    a0, b0 = g.x0, g.x0 + g.width
    a = case.parameters["expansion"] * a0
    shear_modulus = m.E / (2.0 * (1.0 + m.nu))
    exact = tresca_cavity_expansion(a0, b0, a, shear_modulus, m.Su)
    last = history[-1]
    computed = last["reaction_left_r"] / ((a0 + last["u_left_r"]) * g.height)
    outer = b0 + last["u_right_r"]
    return {
        "quantity": "cavity pressure (Pa)",
        "computed": computed,
        "reference": exact["inner_pressure"],
        "relative_error": abs(computed - exact["inner_pressure"]) / exact["inner_pressure"],
        "outer_radius": outer,
        "outer_radius_reference": exact["outer_radius"],
        "plastic_radius_reference": exact["plastic_radius"],
    }
