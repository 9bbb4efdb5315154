"""Plane-strain compression of a Hencky block to 50 % stretch (homogeneous, closed form).

Objective: the finite-strain core reproduces a homogeneous large deformation to round-off.
Model: block W x H, smooth platens (u_y = -(1 - lambda) y t, free right side, symmetry on
the left and bottom), plane strain.  F = diag(lambda_x, lambda, 1) with lambda_x from
sigma_xx = 0; sigma_yy = tau_yy / J (``analytical.hencky_plane_strain_compression``).
Check: sigma_yy = reaction / current width against the closed form, relative error <= 1e-8.
"""

from gpfem_fenicsx.analytical import hencky_plane_strain_compression
from gpfem_fenicsx.case import Case, Dirichlet, Hencky, Loading, MeshSpec, OutputSpec, Rectangle


def case() -> Case:
    return Case(
        name="hencky_compression",
        description="plane-strain compression of a Hencky block to 50% stretch (closed form)",
        analysis="plane_strain",
        formulation="u",
        geometry=Rectangle(width=1.0, height=1.0),
        mesh=MeshSpec(size=0.25, diagonal="crossed"),
        material=Hencky(E=1.0e4, nu=0.3),
        loading=Loading(
            steps=10,
            dirichlet=(
                Dirichlet("left", 0, "0"),
                Dirichlet("bottom", 1, "0"),
                Dirichlet("top", 1, "-(1 - stretch) * y * t"),
            ),
        ),
        output=OutputSpec(reactions=("top",), probes=("right", "top")),
        parameters={"stretch": 0.5},
    )


def reference(case: Case, history: list[dict]) -> dict:
    last = history[-1]
    width = case.geometry.width + last["u_right_x"]
    computed = last["reaction_top_y"] / width
    exact = hencky_plane_strain_compression(
        case.material.E, case.material.nu, case.parameters["stretch"]
    )
    lateral = 1.0 + last["u_right_x"] / case.geometry.width
    return {
        "quantity": "sigma_yy (Pa)",
        "computed": computed,
        "reference": exact["sigma_yy"],
        "relative_error": abs(computed - exact["sigma_yy"]) / abs(exact["sigma_yy"]),
        "lateral_stretch": lateral,
        "lateral_stretch_reference": exact["lambda_x"],
        "lateral_stretch_relative_error": abs(lateral - exact["lambda_x"]) / exact["lambda_x"],
    }
