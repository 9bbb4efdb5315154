"""Axisymmetric thick Hencky cylinder expanded to twice its inner radius (a/a0 = 2).

Objective: large-strain axisymmetric response (hoop stretch 2 at the bore) against an
independent 1-D reference.
Model: wall a0 <= R <= b0 = 2 a0, plane strain in z (u_z = 0 on both faces of a thin slice),
inner face displaced to a = expansion * a0, outer face free; compressible Hencky, nu = 0.3.
The reference integrates radial equilibrium in R and shoots on lambda_r(a0) so that
sigma_r(b0) = 0 (``analytical.hencky_cylinder_expansion``).
Check: inner Cauchy pressure p = reaction / (a h) (per radian), and the outer radius.
"""

from gpfem_fenicsx.analytical import hencky_cylinder_expansion
from gpfem_fenicsx.case import Case, Dirichlet, Hencky, Loading, MeshSpec, OutputSpec, Rectangle


def case() -> Case:
    a0, b0 = 1.0, 2.0
    return Case(
        name="thick_cylinder_large",
        description="axisymmetric Hencky cylinder expanded to a/a0 = 2 (1-D shooting reference)",
        analysis="axisymmetric",
        geometry=Rectangle(x0=a0, width=b0 - a0, height=0.1),
        mesh=MeshSpec(size=(b0 - a0) / 20, diagonal="crossed"),
        material=Hencky(E=1.0e4, nu=0.3),
        loading=Loading(
            steps=20,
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
    exact = hencky_cylinder_expansion(a0, b0, a, m.E, m.nu)
    last = history[-1]
    computed = last["reaction_left_r"] / ((a0 + last["u_left_r"]) * g.height)
    outer = b0 + last["u_right_r"]
    return {
        "quantity": "inner pressure (Pa)",
        "computed": computed,
        "reference": float(exact["inner_pressure"]),
        "relative_error": abs(computed - exact["inner_pressure"]) / exact["inner_pressure"],
        "outer_radius": outer,
        "outer_radius_reference": float(exact["outer_radius"]),
        "outer_radius_relative_error": abs(outer - exact["outer_radius"]) / exact["outer_radius"],
    }
