"""Simple shear of a Hencky block to shear strain gamma = 1 (homogeneous, closed form).

Objective: the kernel's rotation handling (spectral decomposition of b^e) and the Updated
Lagrangian update reproduce a large rotation-dominated deformation exactly.
Model: every boundary node follows u_x = gamma y t, u_y = 0 (F = [[1, gamma t], [0, 1]], J = 1);
sigma = G ln b (``analytical.hencky_simple_shear``).
Check: sigma_xy = top reaction / top length against the closed form, relative error <= 1e-8.
"""

from gpfem_fenicsx.analytical import hencky_simple_shear
from gpfem_fenicsx.case import Case, Dirichlet, Hencky, Loading, MeshSpec, OutputSpec, Rectangle

SIDES = ("left", "right", "bottom", "top")


def case() -> Case:
    return Case(
        name="hencky_simple_shear",
        description="simple shear of a Hencky block to gamma = 1 (closed form)",
        geometry=Rectangle(width=1.0, height=1.0),
        mesh=MeshSpec(size=0.25, diagonal="right"),
        material=Hencky(E=1.0e4, nu=0.3),
        loading=Loading(
            steps=10,
            dirichlet=tuple(Dirichlet(s, 0, "gamma * y * t") for s in SIDES)
            + tuple(Dirichlet(s, 1, "0") for s in SIDES),
        ),
        output=OutputSpec(reactions=("top",)),
        parameters={"gamma": 1.0},
    )


def reference(case: Case, history: list[dict]) -> dict:
    computed = history[-1]["reaction_top_x"] / case.geometry.width
    exact = hencky_simple_shear(case.material.E, case.material.nu, case.parameters["gamma"])
    return {
        "quantity": "sigma_xy (Pa)",
        "computed": computed,
        "reference": exact["sigma_xy"],
        "relative_error": abs(computed - exact["sigma_xy"]) / abs(exact["sigma_xy"]),
        "normal_force_top": history[-1]["reaction_top_y"] / case.geometry.width,
        "normal_force_top_reference": exact["sigma_yy"],
    }
