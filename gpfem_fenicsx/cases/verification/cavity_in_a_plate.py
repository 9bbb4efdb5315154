"""A circular hole expanded in a square plate with fixed sides: a polygon with a hole (gmsh OCC).

Objective: the built-in curved geometry (``geometry.family = "polygon"`` with circular
``holes``, meshed through gmsh OCC) and a radial reaction on a curved boundary.
Model: plane strain, the square [-L, L]^2 (L = 20 a) with the hole r = a = 1 m, its sides
fixed; the hole's particles moved radially by d = 1e-5 a (linear); Hencky, nu = 0.3; h = a/8
within 3 a of the hole, graded to L/10.
Check: the radial reaction on the hole, F = 2 pi a p, against the ring a <= r <= L fixed at L
(plane strain): u = A r + C / r with u(a) = d, u(L) = 0, p = -sigma_r(a) =
-(2 (lambda + mu) A - 2 mu C / a^2); the square's corners lie beyond L, which changes p by
about (a/L)^2 = 0.25 %: <= 1 %.
"""

import math

from gpfem_fenicsx.analytical import lame_constants
from gpfem_fenicsx.case import Case, Dirichlet, Hencky, Loading, MeshSpec, OutputSpec
from gpfem_fenicsx.case.schema import Polygon

RADIUS, HALF_SIDE = 1.0, 20.0
#: keys the case derives other quantities from (the hole's push, the reference's ring)
FIXED_KEYS = {
    "geometry.holes": "the hole's radius is in the radial push and the reference",
    "geometry.vertices": "the plate's half side is the reference ring's outer radius",
}


def case() -> Case:
    L = HALF_SIDE
    fixed = tuple(Dirichlet(side, c, "0") for side in ("bottom", "right", "top", "left")
                  for c in (0, 1))  # fmt: skip
    hole = (Dirichlet("hole", 0, "push * t * x / radius"),
            Dirichlet("hole", 1, "push * t * y / radius"))  # fmt: skip
    return Case(
        name="cavity_in_a_plate",
        description="hole expanded in a square plate with fixed sides (polygon with a hole)",
        geometry=Polygon(vertices=(-L, -L, L, -L, L, L, -L, L),
                         sides=("bottom", "right", "top", "left"), holes=(0.0, 0.0, RADIUS),
                         hole_names=("hole",)),
        mesh=MeshSpec(generator="gmsh", size=L / 10, size_near=RADIUS / 8,
                      near_radius=3 * RADIUS),
        material=Hencky(E=1.0e4, nu=0.3),
        loading=Loading(steps=1, dirichlet=fixed + hole),
        output=OutputSpec(radial_reactions=("hole",)),
        parameters={"push": 1.0e-5 * RADIUS, "radius": RADIUS},
    )


def reference(case: Case, history: list[dict]) -> dict:
    m, a, b = case.material, case.geometry.holes[2], max(case.geometry.vertices)
    lam, mu = lame_constants(m.E, m.nu)
    d = case.parameters["push"]
    A = d * a / (a * a - b * b)
    C = -A * b * b
    exact = -(2.0 * (lam + mu) * A - 2.0 * mu * C / (a * a))
    computed = history[-1]["reaction_hole_radial"] / (2.0 * math.pi * a)
    return {
        "quantity": "pressure on the hole p = F / (2 pi a) (Pa)",
        "computed": computed,
        "reference": exact,
        "relative_error": abs(computed - exact) / abs(exact),
    }
