"""A Cam clay block compressed at constant cell pressure (drained): the critical state.

Objective: the hyperelastic Modified Cam clay kernel runs inside the solver, with an initial
stress, and the block reaches the analytic critical-state stress.
Model: 1 x 1 block (R in [0, 1] in axisymmetry), smooth platens u_y = -(1 - stretch) y t,
symmetry/axis on the left, cell pressure sigma_c (a follower pressure) on the right side,
initially isotropic sigma'_0 = sigma_c, normally consolidated (pc0 = sigma_c), alpha = 0,
lambda* = 0.04 so that the critical state is reached at moderate strain.
Reference (Cauchy, compression positive), critical state q = M p', with sigma_h = sigma_c:
* axisymmetric (triaxial): sigma_v = sigma_c (3 + 2 M)/(3 - M);
* plane strain: at the critical state the plastic flow is deviatoric and in plane, so the
  out-of-plane deviator vanishes, sigma_z = p' = (sigma_v + sigma_h)/2 and
  sqrt(3)/2 (sigma_v - sigma_h) = M p': sigma_v = sigma_c (sqrt(3) + M)/(sqrt(3) - M).
The homogeneous response is also the Gauss-point drained triaxial path (``gpfem
material-test --path drained_triaxial``), compared step by step in the tests.
"""

import math

from gpfem_fenicsx.case import Case, Dirichlet, Loading, MeshSpec, OutputSpec, Pressure, Rectangle
from gpfem_fenicsx.case.schema import CamClay

CELL = 1.0e5


#: keys this case derives other quantities from when it builds the case: --set refuses them
FIXED_KEYS = {
    "material.lambda_star": "the stretch at which the block reaches its critical state",
}


def case() -> Case:
    return Case(
        name="cam_clay_block",
        description="Cam clay block at constant cell pressure to the critical state",
        analysis="axisymmetric",
        geometry=Rectangle(width=1.0, height=1.0),
        mesh=MeshSpec(size=0.5, diagonal="crossed"),
        material=CamClay(
            kappa_star=0.016,
            lambda_star=0.04,
            alpha=0.0,
            G0=4.0e6,
            p0=1.0e5,
            M=1.0,
            sigma_v0=CELL,
            sigma_h0=CELL,
            pc0=CELL,
        ),
        loading=Loading(
            steps=40,
            dirichlet=(
                Dirichlet("left", 0, "0"),
                Dirichlet("bottom", 1, "0"),
                Dirichlet("top", 1, "-(1 - stretch) * y * t"),
            ),
            pressure=(Pressure("right", "cell"),),
        ),
        output=OutputSpec(reactions=("top",), probes=("right",)),
        parameters={"stretch": math.exp(-0.4), "cell": CELL},
    )


def critical_state_stress(case: Case) -> float:
    """Vertical Cauchy stress at the critical state (Pa, compression positive)."""
    M = case.material.M
    cell = case.parameters["cell"]
    if case.analysis == "axisymmetric":
        return cell * (3 + 2 * M) / (3 - M)
    return cell * (math.sqrt(3) + M) / (math.sqrt(3) - M)


def vertical_stress(case: Case, row: dict) -> float:
    """Mean vertical Cauchy stress on the top from the reaction (compression positive)."""
    if case.analysis == "axisymmetric":
        width = case.geometry.width + row["u_right_r"]
        return -row["reaction_top_z"] / (0.5 * width**2)
    width = case.geometry.width + row["u_right_x"]
    return -row["reaction_top_y"] / width


def reference(case: Case, history: list[dict]) -> dict:
    computed = vertical_stress(case, history[-1])
    exact = critical_state_stress(case)
    return {
        "quantity": "critical-state vertical stress sigma_v (Pa)",
        "computed": computed,
        "reference": exact,
        "relative_error": abs(computed - exact) / exact,
    }
