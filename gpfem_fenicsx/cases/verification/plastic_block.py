"""A block compressed to failure between smooth platens: the analytic limit stress.

Objective: the elastoplastic kernels run inside the solver and reach each model's limit.
Model: 1 x 1 block (R in [0, 1] in axisymmetry), smooth platens u_y = -(1 - stretch) y t,
symmetry/axis on the left, free right side; Tresca by default
(``--set material.model=von_mises``, ``--set analysis=axisymmetric``), E/Su = 1e4, nu = 0.3.
Limit Kirchhoff stress |tau_yy|: Tresca 2 Su (plane strain and triaxial; at the rounded
triaxial corner 2 Su cos(30)/K(30)); von Mises 2 Su in plane strain (sigma_zz = mean, so
sqrt(3 J2) = sqrt(3)/2 |sigma_yy|) and sqrt(3) Su in axisymmetry (q = sqrt(3 J2)).
Cauchy = tau / J with J - 1 ~ Su/K ~ 1e-4, so the check is |sigma_yy| against the limit
within 1e-3.
"""

import math

from gpfem_fenicsx.case import Case, Dirichlet, Loading, MeshSpec, OutputSpec, Rectangle
from gpfem_fenicsx.case.schema import Tresca

#: keys this case derives other quantities from when it builds the case: --set refuses them
FIXED_KEYS = {
    "material.H": "the limit stress it is checked against (perfect plasticity, H = 0)",
}


def case() -> Case:
    return Case(
        name="plastic_block",
        description="block compressed to failure (Tresca / von Mises limit stress)",
        geometry=Rectangle(width=1.0, height=1.0),
        mesh=MeshSpec(size=0.25, diagonal="crossed"),
        material=Tresca(E=1.0e4, nu=0.3, Su=1.0),
        loading=Loading(
            steps=20,
            dirichlet=(
                Dirichlet("left", 0, "0"),
                Dirichlet("bottom", 1, "0"),
                Dirichlet("top", 1, "-(1 - stretch) * y * t"),
            ),
        ),
        output=OutputSpec(reactions=("top",), probes=("right",)),
        parameters={"stretch": 0.98},
    )


def limit_stress(case: Case) -> float:
    """Analytic |tau_yy| at failure for the case's model and analysis."""
    m = case.material
    if m.model == "von_mises":
        return math.sqrt(3.0) * m.Su if case.analysis == "axisymmetric" else 2.0 * m.Su
    if m.model == "tresca":
        if case.analysis == "axisymmetric":
            from gpfem_fenicsx.materials.yield_surfaces import lode_factor

            return 2.0 * m.Su * math.cos(math.pi / 6) / lode_factor(1.0, m.lode_rounding)[0]
        return 2.0 * m.Su
    raise ValueError(f"no limit stress for material {m.model}")


def reference(case: Case, history: list[dict]) -> dict:
    last = history[-1]
    width = (
        case.geometry.width + last["u_right_x" if case.analysis == "plane_strain" else "u_right_r"]
    )
    if case.analysis == "axisymmetric":
        computed = -last["reaction_top_z"] / (0.5 * width**2)
    else:
        computed = -last["reaction_top_y"] / width
    exact = limit_stress(case)
    return {
        "quantity": "limit stress |sigma_yy| (Pa)",
        "computed": computed,
        "reference": exact,
        "relative_error": abs(computed - exact) / exact,
    }
