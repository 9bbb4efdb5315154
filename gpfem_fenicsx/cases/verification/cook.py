"""Cook's membrane, nearly incompressible: the locking test of the mixed formulations.

Objective: P1 displacements lock at nu -> 0.5; the mixed forms (u-p, u-J, u-J-p with PPP)
converge to the published tip displacement.  Model (references.md, "Cook's membrane"):
trapezoid (0, 0), (48, 44), (48, 60), (0, 44) mm, left edge clamped, uniform shear on the
right edge with total force 100 N per mm thickness, plane strain, Hencky with E = 240.565 MPa,
nu = 0.4999.  The load is scaled by ``load_scale`` = 1e-3 so that the response is linear
(strains ~ 1e-4): the vertical displacement of the top-right corner divided by
``load_scale`` is compared with the small-strain reference, about 8.0 mm (B-bar quads
6.957 / 7.773 / 7.898 / 7.951 / 7.976 / 8.000 for 4 ... 30 per side, still rising slightly);
pure displacement P1 locks at 2.2-2.9 mm.  SI units (m, N, Pa).
"""

from gpfem_fenicsx.case import (
    Case,
    Dirichlet,
    Loading,
    MeshSpec,
    OutputSpec,
    PointProbe,
    Traction,
)  # fmt: skip
from gpfem_fenicsx.case.schema import Hencky, Quadrilateral

REFERENCE_TIP = 8.0e-3  # m, small-strain converged value (load 100 N/mm)


#: keys this case derives other quantities from when it builds the case: --set refuses them
FIXED_KEYS = {
    "material.E": "the published tip displacement it is checked against",
    "material.nu": "the published tip displacement it is checked against",
    "geometry": "the published tip displacement it is checked against",
}
#: the case() argument to use instead
FIXED_KEY_PARAMETERS = {"material.nu": "nu"}
#: the published tip is that of a nearly incompressible membrane: nu from here to 0.5
NEARLY_INCOMPRESSIBLE = 0.4999


def case(nu: float = NEARLY_INCOMPRESSIBLE) -> Case:
    """Cook's membrane; ``nu`` below 0.4999 has no published tip (reference NaN)."""
    return Case(
        name="cook",
        description="Cook's membrane, nu = 0.4999: locking of u, convergence of mixed forms",
        geometry=Quadrilateral(),
        mesh=MeshSpec(divisions=16),
        material=Hencky(E=240.565e6, nu=nu),
        formulation="u-J-p",
        loading=Loading(
            steps=1,
            dirichlet=(Dirichlet("left", 0, "0"), Dirichlet("left", 1, "0")),
            # 100 N/mm over the 16 mm right edge = 6.25 MPa, scaled
            traction=(Traction("right", x="0", y="6.25e6 * load_scale * t"),),
        ),
        output=OutputSpec(probes=("right",), point_probes=(PointProbe("tip", 0.048, 0.060),)),
        parameters={"load_scale": 1.0e-3},
    )


def reference(case: Case, history: list[dict]) -> dict:
    computed = history[-1]["u_tip_y"] / case.parameters["load_scale"]
    published = REFERENCE_TIP if case.material.nu >= NEARLY_INCOMPRESSIBLE else float("nan")
    return {
        "quantity": "tip vertical displacement per unit load scale (m)",
        "computed": computed,
        "reference": published,
        "relative_error": abs(computed - published) / published,
    }
