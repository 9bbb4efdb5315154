"""A block sliding on a rigid plane with friction: the exact friction force.

Objective: the elasto-plastic tangential contact (Coulomb on the contact normal stress, or
adhesion alpha Su) gives the exact friction force at full slip.  Model: an elastic block
1 m x 0.5 m (Hencky; Tresca with a high Su for the adhesion variant, so that it stays
elastic) resting on a rigid plane (a body below y = 0), pressed by a pressure p on its top
and pushed sideways by a displacement u_x = slide t of its left side.  At full slip the
horizontal force on the plane equals mu N (Coulomb, mu = tan delta, N the normal force on the
plane: exact to round-off) or alpha Su L (adhesion, L the contact length); N = p W and L = W
up to the block's lateral strain (1e-4 here).
"""

import math

from gpfem_fenicsx.case import (
    Case,
    ContactSpec,
    Dirichlet,
    Loading,
    MeshSpec,
    OutputSpec,
    Pressure,
    Rectangle,
    RigidBodySpec,
)  # fmt: skip
from gpfem_fenicsx.case.schema import Hencky

WIDTH = 1.0


def case() -> Case:
    plane = RigidBodySpec(
        name="plane",
        parts=((-1.0, -1.0, 2.0, -1.0, 2.0, 0.0, -1.0, 0.0),),
        friction="coulomb",
        friction_angle=20.0,
        adhesion_factor=0.5,
        tangential_penalty=0.05,
    )
    return Case(
        name="sliding_block",
        description="elastic block pressed on a rigid plane and slid: exact friction force",
        geometry=Rectangle(width=WIDTH, height=0.5),
        mesh=MeshSpec(size=0.125),
        material=Hencky(E=1.0e7, nu=0.3),
        loading=Loading(
            steps=10,
            dirichlet=(Dirichlet("left", 0, "slide * t"),),
            pressure=(Pressure("top", "pressure"),),
        ),
        contact=ContactSpec(bodies=(plane,), penalty=1000.0),
        output=OutputSpec(reactions=("left",), fields_every=0),
        parameters={"slide": 0.01, "pressure": 1.0e4},
    )


def friction_limit(case: Case) -> float:
    """Horizontal friction force at full slip (N/m)."""
    body = case.contact.bodies[0]
    if body.friction == "adhesion":
        return body.adhesion_factor * case.material.Su * WIDTH
    return math.tan(math.radians(body.friction_angle)) * case.parameters["pressure"] * WIDTH


def reference(case: Case, history: list[dict]) -> dict:
    last = history[-1]
    computed = abs(last["reaction_plane_x"])
    body = case.contact.bodies[0]
    if body.friction == "coulomb":  # mu N with the computed normal force: exact
        exact = math.tan(math.radians(body.friction_angle)) * abs(last["reaction_plane_y"])
    else:
        exact = friction_limit(case)
    return {
        "quantity": "friction force at full slip (N/m)",
        "computed": computed,
        "reference": exact,
        "relative_error": abs(computed - exact) / exact,
    }
