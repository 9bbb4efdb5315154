"""Small-deformation Prandtl: a smooth rigid strip footing on weightless Tresca soil.

Objective: the limit load of the mixed formulations approaches q/Su = 2 + pi = 5.1416
(Prandtl 1920; references.md "Strip footing") and converges at first order in h, while P1
``u`` overshoots (locking under isochoric plastic flow).
Model: half model (symmetry on the left), footing of width B = 1 m (half width 0.5 on the
top-left), vertical displacement w t prescribed on the footing nodes with u_x free (smooth);
soil 3B wide and 2B deep (the Prandtl mechanism reaches 1.5 B from the centre and about
0.7 B deep), u_x = 0 on the right, fixed base; Tresca with Su = 1 kPa, E/Su = 1e4, nu = 0.495,
so that the mechanism forms at w/B of about 0.002 and strains stay small.  gmsh mesh of size
``size_near`` within ``near_radius`` of the footing edge, graded to ``size`` at 4 near_radius;
refine with size = 8 size_near.  Measured (u-J): 5.839 / 5.538 / 5.370 at size_near = B/8,
B/16, B/32: first order (observed 0.84), Richardson estimate 5.157 (0.3 % above 2 + pi).
Output: q/Su = -2 R_y / (B Su) (the half-model reaction, per unit length) at the end.
"""

import math

from gpfem_fenicsx.case import (
    Case,
    Dirichlet,
    Loading,
    MeshSpec,
    OutputSpec,
    Rectangle,
    SolverSpec,
)  # fmt: skip
from gpfem_fenicsx.case.schema import Tresca

B = 1.0
SU = 1.0e3
PRANDTL = 2.0 + math.pi


#: keys this case derives other quantities from when it builds the case: --set refuses them
FIXED_KEYS = {
    'material.H': "Prandtl's 2 + pi (perfect plasticity, H = 0)",
}


def case() -> Case:
    return Case(
        name="prandtl",
        description="smooth strip footing on Tresca soil, small strain: q/Su -> 2 + pi",
        geometry=Rectangle(width=3.0 * B, height=2.0 * B, footing_width=0.5 * B),
        mesh=MeshSpec(generator="gmsh", size=0.5 * B, size_near=B / 16, near_radius=B),
        material=Tresca(E=1.0e4 * SU, nu=0.495, Su=SU),
        formulation="u-J",
        loading=Loading(
            steps=30,
            dirichlet=(
                Dirichlet("left", 0, "0"),
                Dirichlet("right", 0, "0"),
                Dirichlet("bottom", 0, "0"),
                Dirichlet("bottom", 1, "0"),
                Dirichlet("footing", 1, "-settlement * t"),
            ),
        ),
        # converged steps take <= 7 iterations: cut early instead of wandering at collapse
        solver=SolverSpec(max_iterations=12),
        output=OutputSpec(reactions=("footing",), fields_every=0),
        parameters={"settlement": 0.003 * B, "footing_width": B},
    )


def bearing_factor(case: Case, row: dict) -> float:
    """Q / Su of the whole footing from the half-model reaction."""
    return -2.0 * row["reaction_footing_y"] / (case.parameters["footing_width"] * case.material.Su)


def reference(case: Case, history: list[dict]) -> dict:
    computed = bearing_factor(case, history[-1])
    return {
        "quantity": "bearing factor q/Su at w/B = 0.003",
        "computed": computed,
        "reference": PRANDTL,
        "relative_error": abs(computed - PRANDTL) / PRANDTL,
    }
