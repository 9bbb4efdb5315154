"""Axisymmetric thick cylinder under internal pressure at small strain, against Lamé.

Objective: the axisymmetric reduction (R-weighted measures, hoop stretch 1 + u_R/R, follower
pressure by Nanson's formula) is right.
Model: wall a <= R <= b, a slice of height h with u_z = 0 on both faces (plane strain in z),
inner pressure p (p/E = 1e-4), outer face free; Hencky, nu = 0.3; mesh size (b - a)/20.
Check: inner radial displacement against u_r(a) = (1 + nu)/E [(1 - 2 nu) A a + C/a], <= 1 %.
"""

from gpfem_fenicsx.analytical import lame_thick_cylinder
from gpfem_fenicsx.case import (
    Case,
    Dirichlet,
    Hencky,
    Loading,
    MeshSpec,
    OutputSpec,
    Pressure,
    Rectangle,
)  # fmt: skip


def case() -> Case:
    a, b = 1.0, 2.0
    return Case(
        name="thick_cylinder_lame",
        description="axisymmetric thick cylinder, internal pressure, small strain (Lame)",
        analysis="axisymmetric",
        geometry=Rectangle(x0=a, width=b - a, height=0.1),
        mesh=MeshSpec(size=(b - a) / 20, diagonal="crossed"),
        material=Hencky(E=1.0e4, nu=0.3),
        loading=Loading(
            steps=2,
            dirichlet=(Dirichlet("bottom", 1, "0"), Dirichlet("top", 1, "0")),
            pressure=(Pressure("left", "pressure * t"),),
        ),
        output=OutputSpec(probes=("left", "right")),
        parameters={"pressure": 1.0},
    )


def reference(case: Case, history: list[dict]) -> dict:
    g, m = case.geometry, case.material
    a, b = g.x0, g.x0 + g.width
    exact = lame_thick_cylinder(a, b, case.parameters["pressure"], m.E, m.nu, [a, b])["u_r"]
    computed = history[-1]["u_left_r"]
    return {
        "quantity": "inner radial displacement u_r(a) (m)",
        "computed": computed,
        "reference": float(exact[0]),
        "relative_error": abs(computed - exact[0]) / abs(exact[0]),
        "outer_displacement": history[-1]["u_right_r"],
        "outer_displacement_reference": float(exact[1]),
    }
