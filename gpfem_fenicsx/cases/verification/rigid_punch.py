"""A smooth rigid punch in penalty contact: the Prandtl footing driven by contact.

Objective: the nodal penalty contact reproduces the prescribed-displacement footing of the
same mesh (``prandtl``), with a load error O(1 / contact.penalty).  Same soil, mesh and
loading as ``prandtl``, but the footing nodes are free: a rigid frictionless rectangle
(x from -0.1 B to B/2 + e, e = 0.003 pi B so that its corner is on no mesh node; y from the surface
to 0.5 B above it) moves down by w t.  Output: q/Su from the body's force on the soil.
"""

import math
from dataclasses import replace

from gpfem_fenicsx.case import Case, ContactSpec, RigidBodySpec
from gpfem_fenicsx.case.loader import load_case

B = 1.0
EDGE = 0.003 * math.pi * B  # off the nodes of the graded meshes (a corner on a node never acts)


#: keys this case derives other quantities from when it builds the case: --set refuses them
FIXED_KEYS = {
    'material.H': "Prandtl's 2 + pi (perfect plasticity, H = 0)",
    'geometry': "the punch's position on the soil surface",
}


def case() -> Case:
    base = load_case("verification/prandtl").case
    top = base.geometry.y0 + base.geometry.height
    punch = RigidBodySpec(
        name="punch",
        parts=((-0.1 * B, top, 0.5 * B + EDGE, top, 0.5 * B + EDGE, top + 0.5 * B,
                -0.1 * B, top + 0.5 * B),),
        displacement_y="-settlement * t",
    )  # fmt: skip
    dirichlet = tuple(d for d in base.loading.dirichlet if d.boundary != "footing")
    return replace(
        base,
        name="rigid_punch",
        description="Prandtl footing driven by a rigid frictionless punch (penalty contact)",
        loading=replace(base.loading, dirichlet=dirichlet),
        contact=ContactSpec(bodies=(punch,), penalty=100.0),
        output=replace(base.output, reactions=()),
    )


def reference(case: Case, history: list[dict]) -> dict:
    import math

    computed = -2.0 * history[-1]["reaction_punch_y"] / (B * case.material.Su)
    exact = 2.0 + math.pi
    return {
        "quantity": "bearing factor q/Su at w/B = 0.003 (contact)",
        "computed": computed,
        "reference": exact,
        "relative_error": abs(computed - exact) / exact,
    }
