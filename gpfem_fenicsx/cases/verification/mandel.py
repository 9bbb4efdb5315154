"""Mandel's problem: a saturated slab squeezed between rigid, smooth, impermeable platens.

Objective: the two-dimensional coupling of the hydro-mechanical forms, the Mandel-Cryer rise
of the centre pore pressure above its undrained value, and the undrained limit (references.md
"Mandel's problem"; Cheng & Detournay 1988).
Model: the quarter 0 <= x <= a, 0 <= y <= b (a = 1 m, b = 0.2 m) with symmetry on the left
and bottom (impermeable), the right side drained (pw = 0) and traction-free; Hencky skeleton
E = 1000 kPa, nu = 0.2; water K_w = 2.2 GPa, porosity 0.3 (B = 0.9999, nu_u = 0.49996);
mobility k / gamma_w = 1e-6 m^2/(Pa s).  The platen (top) carries the mean stress
sigma = 1 kPa.  It is rigid, so its motion is uniform; the case prescribes that motion,
u_y = b eps_yy(t) from the closed form (a sum of exponentials in ``time``), applied in an
undrained first step of t* = 1e-6 (``parameters.loading_time`` is that step's duration, keep
it equal to ``loading.schedule.0.duration``), which gives the same solution as the
force-controlled problem (uniqueness); the platen force it takes is reported as a check
(exact: a sigma).
Reference: p(x, t) at probes x / a = 0, 0.25, 0.5, 0.75 on the bottom, t* = c t / a^2.
"""

import numpy as np

from gpfem_fenicsx.analytical import (
    mandel_consolidation_coefficient,
    mandel_pressure,
    mandel_vertical_strain_terms,
    poroelastic_constants,
)
from gpfem_fenicsx.case import (
    Case,
    Dirichlet,
    DrainedBoundary,
    HydraulicsSpec,
    Loading,
    MeshSpec,
    OutputSpec,
    PointProbe,
    Rectangle,
    TimeSegment,
)  # fmt: skip
from gpfem_fenicsx.case.schema import Hencky

A, B_HEIGHT = 1.0, 0.2
E, NU = 1.0e6, 0.2
SIGMA = 1.0e3
MOBILITY = 1.0e-6
WATER, POROSITY = 2.2e9, 0.3
PROBES = tuple(PointProbe(f"x{k}", 0.25 * k * A, 0.0) for k in range(4))
TERMS = 40


def _constants(mobility: float = MOBILITY):
    c = poroelastic_constants(E, NU, POROSITY, WATER)
    cv = mandel_consolidation_coefficient(mobility, c["B"], c["G"], NU, c["nu_u"])
    return c, cv


def platen_displacement(mobility: float = MOBILITY) -> str:
    """u_y(top) = b eps_yy(time) of the closed form, as a case expression of ``time``."""
    c, cv = _constants(mobility)
    constant, coef, roots = mandel_vertical_strain_terms(NU, c["nu_u"], TERMS)
    rate = roots**2 * cv / A**2
    series = " + ".join(f"{k:.15e} * exp(-{r:.15e} * time)" for k, r in zip(coef, rate))
    scale = B_HEIGHT * SIGMA / c["G"]
    return f"minimum(time / loading_time, 1) * {scale:.15e} * ({constant} + {series})"


#: keys this case derives other quantities from when it builds the case: --set refuses them
FIXED_KEYS = {
    "material.E": "the platen motion and the closed form",
    "material.nu": "the platen motion and the closed form",
    "geometry.width": "the platen motion and the closed form",
    "geometry.height": "the platen motion and the closed form",
    "hydraulics.permeability": "the platen motion and the closed form",
    "hydraulics.porosity": "the platen motion and the closed form",
    "hydraulics.water_bulk_modulus": "the platen motion and the closed form",
}
#: the case() argument to use instead
FIXED_KEY_PARAMETERS = {'hydraulics.permeability': 'mobility'}


def case(early_steps: int = 20, late_steps: int = 30, undrained: float = 1e-6,
         mobility: float = MOBILITY) -> Case:  # fmt: skip
    _, cv = _constants(mobility)
    T = A**2 / cv  # t* = 1
    return Case(
        name="mandel",
        description="Mandel's problem: the Mandel-Cryer effect (u-pw forms)",
        formulation="u-J-pw",
        geometry=Rectangle(width=A, height=B_HEIGHT),
        mesh=MeshSpec(size=0.025),
        material=Hencky(E=E, nu=NU),
        loading=Loading(
            schedule=(
                TimeSegment(1, undrained * T),
                TimeSegment(early_steps, 0.1 * T),
                TimeSegment(late_steps, 0.9 * T),
            ),
            dirichlet=(
                Dirichlet("left", 0, "0"),
                Dirichlet("bottom", 1, "0"),
                Dirichlet("top", 1, platen_displacement(mobility)),
            ),
        ),
        hydraulics=HydraulicsSpec(
            permeability=mobility * 9.81e3,
            water_bulk_modulus=WATER,
            porosity=POROSITY,
            drained=(DrainedBoundary("right", "0"),),
        ),
        output=OutputSpec(fields_every=0, reactions=("top",), point_probes=PROBES),
        # the platen reaches its undrained position at the end of the first segment
        parameters={"loading_time": undrained * T},
    )


def time_factor(case: Case, row: dict) -> float:
    """t* = c t / a^2 of a history row."""
    _, cv = _constants(case.hydraulics.mobility)
    return row["physical_time"] * cv / A**2


def exact_pressure(case: Case, x_over_a, t_star: float) -> np.ndarray:
    """Closed-form p(x, t*) (Pa) for this case's constants."""
    c, _ = _constants(case.hydraulics.mobility)
    return mandel_pressure(x_over_a, t_star, SIGMA, c["B"], NU, c["nu_u"], n=200)


def undrained_pressure() -> float:
    """p0 = sigma B (1 + nu_u) / 3, the uniform pressure just after loading."""
    c, _ = _constants()
    return SIGMA * c["B"] * (1 + c["nu_u"]) / 3


def results(case: Case, history: list[dict]) -> dict:
    p0 = undrained_pressure()
    rows = []
    for row in history:
        ts = time_factor(case, row)
        exact = exact_pressure(case, [p.x / A for p in PROBES], max(ts, 1e-9))
        computed = np.array([row[f"pw_{p.name}"] for p in PROBES])
        rows.append((ts, computed[0] / p0, exact[0] / p0,
                     float(np.max(np.abs(computed - exact))) / p0,
                     -row["reaction_top_y"] / (A * SIGMA)))  # fmt: skip
    t, centre, centre_exact, err, force = map(np.array, zip(*rows))
    peak = int(np.argmax(centre))
    return {
        "mandel": {
            "undrained_pressure": p0,
            "peak_centre_pressure": float(centre[peak]),
            "peak_time_factor": float(t[peak]),
            "exact_peak_centre_pressure": float(centre_exact.max()),
            "max_pressure_error": float(err[1:].max()),
            "platen_force_range": [float(force[1:].min()), float(force[1:].max())],
        }
    }


def reference(case: Case, history: list[dict]) -> dict:
    r = results(case, history)["mandel"]
    return {
        "quantity": "peak centre pore pressure / p0 (Mandel-Cryer)",
        "computed": r["peak_centre_pressure"],
        "reference": r["exact_peak_centre_pressure"],
        "relative_error": abs(r["peak_centre_pressure"] / r["exact_peak_centre_pressure"] - 1),
    }
