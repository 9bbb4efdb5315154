"""Terzaghi's one-dimensional consolidation of a saturated column (u-pw forms, FPL).

Objective: the hydro-mechanical formulations against the series solution, on the column of
the Kratos GeoMechanics test (references.md "Terzaghi consolidation").
Model: column H = 1 m, width 0.1 m, Hencky skeleton E = 1000 kPa, nu = 0 (M_oed = E),
intrinsic permeability 1.17982e-15 m^2 and water viscosity 1e-3 Pa s, so
c_v = (kappa / mu) M_oed = 1.17982e-6 m^2/s; nearly incompressible water K_w = 2.2 GPa.
Smooth rigid sides (u_x = 0) and base (u_y = 0), impermeable except the drained top (pw = 0),
where a load q = 1 kPa (q / E = 1e-3: geometrically linear) is applied in a first step of
``undrained_tv`` (T_v = 1e-6: undrained), then held over ``steps`` equal steps to T_v = ``tv_end``
(default 100 steps, dT_v = 0.01, the Kratos set-up).
Reference: u / u0 = sum (2/M) sin(M Z) exp(-M^2 T_v) at the probes (every 0.1 m on the left
side) and U = 1 - sum (2/M^2) exp(-M^2 T_v) (from the settlement: U = s(t) / s_end with
s_end = the drained Hencky settlement).  ``reference`` reports the RMS pressure error /q at
T_v = 0.2 (the Kratos comparison); ``results`` adds the RMS errors and U at T_v = 0.1, 0.2,
0.5 and 1 (or those <= tv_end).
"""

import math

import numpy as np

from gpfem_fenicsx.analytical import terzaghi_degree, terzaghi_pressure
from gpfem_fenicsx.case import (
    Case,
    Dirichlet,
    DrainedBoundary,
    HydraulicsSpec,
    Loading,
    MeshSpec,
    OutputSpec,
    PointProbe,
    Pressure,
    Rectangle,
    TimeSegment,
)  # fmt: skip
from gpfem_fenicsx.case.schema import Hencky

H = 1.0
E = 1.0e6
KAPPA, MU = 1.17982e-15, 1.0e-3
CV = KAPPA / MU * E  # nu = 0: M_oed = E
LOAD = 1.0e3
PROBES = tuple(PointProbe(f"z{k}", 0.0, H - 0.1 * k) for k in range(11))
CHECK_TV = (0.1, 0.2, 0.5, 1.0)


#: keys this case derives other quantities from when it builds the case: --set refuses them
FIXED_KEYS = {
    'geometry.height': "the probe depths and the closed form's drainage length",
}


def case(steps: int = 100, tv_end: float = 1.0, undrained_tv: float = 1e-6) -> Case:
    t_end = tv_end * H**2 / CV
    return Case(
        name="terzaghi",
        description="Terzaghi 1-D consolidation of a saturated column (u-pw forms, FPL)",
        formulation="u-J-pw",
        geometry=Rectangle(width=0.1, height=H),
        mesh=MeshSpec(size=0.025),
        material=Hencky(E=E, nu=0.0),
        loading=Loading(
            schedule=(
                TimeSegment(1, undrained_tv * H**2 / CV),
                TimeSegment(steps, t_end),
            ),
            dirichlet=(
                Dirichlet("left", 0, "0"),
                Dirichlet("right", 0, "0"),
                Dirichlet("bottom", 1, "0"),
            ),
            pressure=(Pressure("top", "load"),),
        ),
        hydraulics=HydraulicsSpec(
            intrinsic_permeability=KAPPA,
            viscosity=MU,
            water_bulk_modulus=2.2e9,
            porosity=0.3,
            drained=(DrainedBoundary("top", "0"),),
        ),
        output=OutputSpec(fields_every=0, probes=("top",), point_probes=PROBES),
        parameters={"load": LOAD},
    )


def drained_settlement(case: Case) -> float:
    """Final settlement of the Hencky column under the load (uniaxial strain, nu = 0).

    Cauchy sigma_yy = E ln(l) / l = -q for the stretch l (nu = 0: no lateral stress), solved
    by Newton; settlement H (1 - l).
    """
    q = case.parameters["load"]
    E_ = case.material.E
    stretch = 1.0 - q / E_
    for _ in range(50):
        g = E_ * math.log(stretch) / stretch + q
        dg = E_ * (1.0 - math.log(stretch)) / stretch**2
        stretch -= g / dg
    return case.geometry.height * (1.0 - stretch)


def _time_factor(case: Case, row: dict) -> float:
    k = case.hydraulics.intrinsic_permeability / case.hydraulics.viscosity
    return row["physical_time"] * k * case.material.E / case.geometry.height**2


def errors_at(case: Case, history: list[dict], tv: float) -> dict:
    """RMS (pw - exact) / q over the probes and U against the series, at the row nearest tv."""
    row = min(history, key=lambda r: abs(_time_factor(case, r) - tv))
    tv_row = _time_factor(case, row)
    q = case.parameters["load"]
    depth = np.array([H - p.y for p in PROBES]) / H
    computed = np.array([row[f"pw_{p.name}"] for p in PROBES]) / q
    exact = terzaghi_pressure(depth, tv_row)
    axial = "u_top_z" if case.analysis == "axisymmetric" else "u_top_y"
    degree = -row[axial] / drained_settlement(case)
    return {
        "Tv": tv_row,
        "rms_pressure_error": float(np.sqrt(np.mean((computed - exact) ** 2))),
        "degree": degree,
        "degree_exact": terzaghi_degree(tv_row),
        "degree_error": abs(degree - terzaghi_degree(tv_row)),
    }


def results(case: Case, history: list[dict]) -> dict:
    tv_end = _time_factor(case, history[-1])
    out = {}
    for tv in CHECK_TV:
        if tv <= tv_end * (1 + 1e-9):
            out[f"Tv_{tv:g}"] = errors_at(case, history, tv)
    return {"terzaghi": out}


def reference(case: Case, history: list[dict]) -> dict:
    e = errors_at(case, history, 0.2 if _time_factor(case, history[-1]) >= 0.2 else 0.0)
    return {
        "quantity": "RMS pore-pressure error / q at T_v = 0.2",
        "computed": e["rms_pressure_error"],
        "reference": 0.0,
        "relative_error": e["rms_pressure_error"],
        "degree_of_consolidation": e["degree"],
        "degree_exact": e["degree_exact"],
    }
