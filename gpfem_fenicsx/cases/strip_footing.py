"""Rigid strip footing pushed into weightless Tresca clay (the seed's set-up), PFEM remeshing.

Kardani et al (2015) / G-PFEM set-up (references.md "Strip footing"): footing width B = 1 m,
soil 10 B wide and 5 B deep modelled as a half (5 B x 5 B, symmetry on the left), u_x = 0 on
the far side, fixed base; weightless uniform Tresca, E = 100 kPa, nu = 0.495, Su = 1 kPa
(G = 33.4 kPa, Ir = 33.4).  The footing is a rigid body in penalty contact, smooth
(frictionless, default) or rough (``--set contact.bodies.0.friction=adhesion``, alpha = 1),
pushed down by ``penetration`` (default 1 B).
Footing condition (``--set parameters.footing=...``): ``contact`` (the rigid body, default);
``prescribed``, the benchmark's own condition (Kardani et al 2015): the particles on the
footing base, tagged through every remesh (a particle inserted between two of them is tagged
too), carry u_x = 0 and u_y = -z, a rough footing; ``prescribed_smooth``: u_x free and u_y =
-z only on the tagged particles currently under the footing (|x| <= B/2) and on its base, so a
particle that slides past the edge is released (and not pinned again above the base).  The
force is the consistent reaction of those dofs.
PFEM (default): the particles are remeshed every 4 steps and whenever a cell angle falls below
15 degrees; yielding cells larger than ``remeshing.min_size`` get a particle at their centroid,
crowded and sliver-making particles are removed, the soil boundary is split onto the footing
where a stretched edge crosses it (``remeshing.wrap_bodies``), the Gauss-point history is
mapped by ``remeshing.mapping`` (centroid, or ``least-squares``) and the transfer imbalance is
released over 4 steps.  Default resolution: the seed's extra-coarse mesh, h = B/8 at the
footing edge (542 cells); coarse: ``--set mesh.size_near=0.0625 --set remeshing.min_size=0.0625``.
Without remeshing (``--set remeshing.enabled=false``) the run stops when the smallest cell
angle falls below ``output.stop_min_angle`` (5 degrees): ``summary.json`` reports that depth.
Ir = 500 variant: ``--set material.E=1495e3`` (failure at small displacement,
``--set parameters.penetration=0.05``).
Newton tolerance: residual below 1e-6 E L (0.5 N/m, 1e-4 of the footing load): the
elasto-plastic residual with its yield and contact kinks stalls at 1e-5 to 1e-4 of the load
near the collapse mechanism, and stricter tolerances only cut steps.  Stress update: the
implicit return in principal log strains (``material.integration = "implicit"``; exact on
Tresca's flat sides, where plane-strain flow sits; consistent tangent), 2.5x faster
than the explicit Sloan substepping (``--set material.integration=explicit``, STOL = 1e-4)
on this run.
history.csv: ``displacement`` (m, the footing's) and ``force`` (N/m, whole footing = 2 x the
half model); summary.json: ``bearing_factor`` Nc = F / (B Su) at the final depth and
``peak_bearing_factor``.
"""

from gpfem_fenicsx.case import (
    Case,
    ContactSpec,
    Dirichlet,
    Loading,
    MeshSpec,
    OutputSpec,
    Rectangle,
    RemeshingSpec,
    RigidBodySpec,
    SolverSpec,
)  # fmt: skip
from gpfem_fenicsx.case.errors import CaseError
from gpfem_fenicsx.case.schema import Tresca
from gpfem_fenicsx.contact.shapes import footing as footing_shape

B = 1.0
EDGE = B / 64  # the corner beyond the edge node of the initial mesh (B/8 or B/16 there)
#: radius of a rounded footing edge (0: sharp, the seed's footing).  B/32 removed the 20-35 %
#: one-step drops of Nc when a particle passes the sharp edge, but raised Nc at z/B = 1 from
#: 7.3 to 8.6 and stalled the B/16 mesh at z/B = 0.04 (benchmarks/results/*rounded_corner*)
CORNER = 0.0


#: ``parameters.footing`` -> the number recorded in ``case.parameters["footing_condition"]``
FOOTING_CONDITIONS = {"contact": 0, "prescribed": 1, "prescribed_smooth": 2}


#: smooth prescribed base: a tagged particle is held while it is under the footing (x <= B/2)
#: and on its base (y no higher than the base level y0 + height - z, to 1e-6 B): one that slid
#: past the edge and rose beside it is not pinned again above the base if it moves back in
UNDER_THE_BASE = ("minimum(0.5 * footing_width - xc, "
                  "y0 + height - penetration * t + 1e-6 * footing_width - yc)")  # fmt: skip


def _prescribed_base(smooth: bool) -> tuple[Dirichlet, ...]:
    """u_y = -z on the footing base (only under the footing when smooth), and u_x = 0 (rough)."""
    vertical = Dirichlet("footing", 1, "-penetration * t", region=UNDER_THE_BASE if smooth else "")
    return (vertical,) if smooth else (vertical, Dirichlet("footing", 0, "0"))


#: keys this case derives other quantities from when it builds the case: --set refuses them
FIXED_KEYS = {
    "geometry": "the footing's position on the soil surface, its width B and the mesh grading",
}


def case(footing: str = "contact") -> Case:
    """The footing; ``footing`` is ``contact``, ``prescribed`` or ``prescribed_smooth``."""
    if footing not in FOOTING_CONDITIONS:
        known = ", ".join(FOOTING_CONDITIONS)
        raise CaseError("parameters.footing", f"must be one of {known}, got {footing!r}")
    prescribed = footing != "contact"
    top = 5.0 * B
    body = RigidBodySpec(
        name="footing",
        parts=footing_shape(B + EDGE, 2 * B, -0.5 * B, top, corner_radius=CORNER),
        displacement_y="-penetration * t",
        friction="frictionless",
        adhesion_factor=1.0,
    )  # fmt: skip
    supports = (
        Dirichlet("left", 0, "0"),
        Dirichlet("right", 0, "0"),
        Dirichlet("bottom", 0, "0"),
        Dirichlet("bottom", 1, "0"),
    )
    if prescribed:
        supports = supports + _prescribed_base(smooth=footing == "prescribed_smooth")
    return Case(
        name="strip_footing",
        description=f"rigid strip footing into Tresca clay (Ir = 33), {footing.replace('_', ' ')}",
        geometry=Rectangle(width=5.0 * B, height=5.0 * B, footing_width=0.5 * B),
        mesh=MeshSpec(generator="gmsh", size=0.5 * B, size_near=B / 8, near_radius=0.75 * B),
        material=Tresca(E=100.0e3, nu=0.495, Su=1.0e3, integration="implicit", tolerance=1e-4),
        formulation="u-J",
        # Nc at z/B = 1 (x-coarse): 7.09 with 100 steps, 7.99 with 20, 9.39 with 1; the
        # largest plastic increment of a step (99th percentile of the points) is 0.095, 0.29
        # and 0.70: above 0.15 the answer depends on the step size
        loading=Loading(steps=100, dirichlet=supports, max_plastic_increment=0.15),
        # the contact set only grows within a solve (as on the CPT and the sampler): with the
        # soil wrapped round the corner, particles on the side wall chattered in and out of
        # contact when it was re-detected at every iterate, and Newton gave up at z/B = 0.94
        contact=ContactSpec(bodies=() if prescribed else (body,), penalty=100.0,
                            active_set="growing"),
        # the l2 line search keeps Newton off inverted iterates beside the footing: with the
        # full step, locked P1 `u` gave up at z/B = 0.135 and u-p took 3x longer
        solver=SolverSpec(max_iterations=15, line_search="bt", atol=1e-4),
        remeshing=RemeshingSpec(enabled=True, every=4, min_angle=15.0, min_size=B / 8),
        output=OutputSpec(
            fields_every=10,
            columns={"displacement": "penetration * load_factor",
                     "force": "-2 * reaction_footing_y"},
            stop_min_angle=5.0,
            reactions=("footing",) if prescribed else (),
        ),
        parameters={
            "penetration": 1.0 * B,
            "footing_width": B,
            "footing_condition": float(FOOTING_CONDITIONS[footing]),
        },
    )


#: Nc at z/B = 1 of the locking-free references (references.md "Strip footing"): Kardani et
#: al (2015) 21-noded EALE 6.73, G-PFEM's 3-noded mixed stabilised element 7.16
REFERENCE_BAND = (1.0, 6.73, 7.16)
#: the plot's file name
PLOT = "bearing_capacity.png"


def bearing_factors(case: Case, history: list[dict]) -> tuple[list[float], list[float]]:
    """(z/B, Nc = F / (B Su)) of each converged step."""
    width = case.parameters["footing_width"]
    scale = width * case.material.Su
    return ([row["displacement"] / width for row in history],
            [row["force"] / scale for row in history])  # fmt: skip


def plots(case: Case, history: list[dict], plots_dir) -> None:
    """Nc against z/B, the remeshes marked, the published band and Prandtl's 2 + pi drawn."""
    import math

    from gpfem_fenicsx.output.plots import resistance_figure, write

    depth, nc = bearing_factors(case, history)
    fig = resistance_figure(depth, nc, [row["remeshed"] > 0 for row in history],
                            "footing depth z/B", "Nc = F / (B Su)", case.description,
                            REFERENCE_BAND, ((2.0 + math.pi, "Prandtl 2 + pi"),))  # fmt: skip
    write(fig, plots_dir / PLOT)


def headline(case: Case, summary: dict, out_dir) -> str:
    """The line a run ends with: Nc at the depth reached, the band, the plot."""
    low, high = REFERENCE_BAND[1:]
    return (f"Nc at z/B = {summary['depth_over_B']:.2f}: {summary['bearing_factor']:.2f} "
            f"(published at z/B = 1: {low:g}-{high:g}); plot: {out_dir / 'plots' / PLOT}")


def results(case: Case, history: list[dict]) -> dict:
    """Nc = F / (B Su) at the final depth and the peak, and the depth reached (z/B)."""
    depth, nc = bearing_factors(case, history)
    return {
        "bearing_factor": nc[-1],
        "peak_bearing_factor": max(nc),
        "depth_over_B": depth[-1],
        "min_angle": history[-1]["min_angle"],
    }
