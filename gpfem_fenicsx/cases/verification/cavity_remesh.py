"""Cylindrical cavity expanded to twice its radius in a 2-D quarter annulus, PFEM remeshing.

Objective: what PFEM remeshing and history transfer add to the error of a large-strain
elastoplastic solution with an exact answer.  Model: plane strain, quarter annulus a0 <= r
<= b0 (a0 = 1, b0 = 20 a0; symmetry u_x = 0 on x = 0, u_y = 0 on y = 0; outer face free),
gmsh triangles of size a0 / ``cells_per_radius`` within 8 a0 of the bore (the plastic zone),
graded to 2 a0 beyond.  The bore is displaced radially to a = 2 a0 in ``loading.steps`` (60)
steps (u = (expansion - 1) X t).
Tresca, G / Su = 20 (the plastic radius reaches 7.8 a0 at a = 2 a0), nu = 0.49999, u-J.
Remeshing: every ``remeshing.every`` steps (``remeshing.enabled=false``: none), with
refinement of yielding cells to the bore's size and removal of crowded particles; the number
of remeshes is in summary.json.  Reference: ``analytical.tresca_cavity_expansion`` (as
``cavity_expansion``, the one-cell slice); cavity pressure p = R_r / (pi a / 2) from the bore
particles' radial reaction R_r per unit thickness (``output.radial_reactions``; the x and y
sums would include the symmetry supports' forces at the arc's two end particles).
"""

import math

from gpfem_fenicsx.analytical import tresca_cavity_expansion
from gpfem_fenicsx.case import (
    Annulus,
    Case,
    Dirichlet,
    Loading,
    MeshSpec,
    OutputSpec,
    RemeshingSpec,
)  # fmt: skip
from gpfem_fenicsx.case.errors import CaseError
from gpfem_fenicsx.case.schema import Tresca

A0, B0 = 1.0, 20.0
SU, IR, NU = 1.0, 20.0, 0.49999


#: keys this case derives other quantities from when it builds the case: --set refuses them
FIXED_KEYS = {
    "material.nu": "its closed-form answer (an incompressible solid)",
    "material.H": "its closed-form answer (perfect plasticity, H = 0)",
}


def case(cells_per_radius: float = 5.0) -> Case:
    """The quarter annulus meshed with ``cells_per_radius`` cells per a0 at the bore."""
    if not 2 <= cells_per_radius <= 200:
        raise CaseError(
            "parameters.cells_per_radius", f"must be in [2, 200], got {cells_per_radius:g}"
        )
    size_near = A0 / cells_per_radius
    return Case(
        name="cavity_remesh",
        description="Tresca cavity in a quarter annulus to a/a0 = 2, PFEM remeshing",
        analysis="plane_strain",
        formulation="u-J",
        geometry=Annulus(inner_radius=A0, outer_radius=B0),
        mesh=MeshSpec(generator="gmsh", size=2.0 * A0, size_near=size_near, near_radius=8.0 * A0),
        material=Tresca(E=2.0 * (1.0 + NU) * IR * SU, nu=NU, Su=SU),
        loading=Loading(
            steps=60,
            dirichlet=(
                Dirichlet("left", 0, "0"),
                Dirichlet("bottom", 1, "0"),
                Dirichlet("inner", 0, "(expansion - 1) * x * t"),
                Dirichlet("inner", 1, "(expansion - 1) * y * t"),
            ),
        ),
        remeshing=RemeshingSpec(enabled=True, every=3, min_size=size_near),
        output=OutputSpec(radial_reactions=("inner",), probes=("inner",), fields_every=0),
        parameters={"expansion": 2.0, "cells_per_radius": cells_per_radius},
    )


def reference(case: Case, history: list[dict]) -> dict:
    g, m = case.geometry, case.material
    a0, b0 = g.inner_radius, g.outer_radius
    a = case.parameters["expansion"] * a0
    shear_modulus = m.E / (2.0 * (1.0 + m.nu))
    exact = tresca_cavity_expansion(a0, b0, a, shear_modulus, m.Su)
    last = history[-1]
    computed = last["reaction_inner_radial"] / (0.5 * math.pi * a)
    return {
        "quantity": "cavity pressure (Pa)",
        "computed": computed,
        "reference": exact["inner_pressure"],
        "relative_error": abs(computed - exact["inner_pressure"]) / exact["inner_pressure"],
        "plastic_radius_reference": exact["plastic_radius"],
    }
