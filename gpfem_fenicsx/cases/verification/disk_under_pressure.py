"""A quarter disk compressed by a follower pressure on its arc: the gmsh OCC disk (closed form).

Objective: the built-in circular geometry (``geometry.family = "disk"``, a sector meshed
through gmsh OCC), its named boundaries and a follower pressure on a curved boundary at
finite strain.
Model: plane strain, the sector 0 <= r <= R = 1 m, 0 <= phi <= 90 deg at h = R/10; rollers on
its straight sides (``start``: u_y = 0, ``end``: u_x = 0); the pressure p on ``arc`` in
10 steps; Hencky, E = 10 kPa, nu = 0.3, p = 5 kPa (in-plane stretch 0.83).
Check: the deformation is homogeneous, F = diag(lambda, lambda, 1) with sigma_rr = -p
(``analytical.hencky_in_plane_pressure``), and exact for P1 on the polygonal arc: the
stretch of the particles at (R, 0) and (0, R), 1 + u / R, within 1e-8 (the Newton
tolerance).
"""

from gpfem_fenicsx.analytical import hencky_in_plane_pressure
from gpfem_fenicsx.case import (
    Case,
    Dirichlet,
    Disk,
    Hencky,
    Loading,
    MeshSpec,
    OutputSpec,
    PointProbe,
    Pressure,
)

RADIUS = 1.0
#: keys the case derives other quantities from (the probes sit on the arc's ends)
FIXED_KEYS = {
    "geometry.radius": "the probes sit at the ends of the arc, r = R",
    "geometry.angle": "the rollers and the probes are those of a quarter disk",
}


def case() -> Case:
    return Case(
        name="disk_under_pressure",
        description="quarter disk under a follower pressure on its arc (gmsh OCC disk)",
        geometry=Disk(radius=RADIUS, angle=90.0),
        mesh=MeshSpec(generator="gmsh", size=RADIUS / 10),
        material=Hencky(E=1.0e4, nu=0.3),
        loading=Loading(
            steps=10,
            dirichlet=(Dirichlet("start", 1, "0"), Dirichlet("end", 0, "0")),
            pressure=(Pressure("arc", "p * t"),),
        ),
        output=OutputSpec(
            point_probes=(PointProbe("rim", RADIUS, 0.0), PointProbe("apex", 0.0, RADIUS))
        ),
        parameters={"p": 5.0e3},
    )


def reference(case: Case, history: list[dict]) -> dict:
    m, R = case.material, case.geometry.radius
    exact = hencky_in_plane_pressure(m.E, m.nu, case.parameters["p"])
    last = history[-1]
    rim, apex = 1.0 + last["u_rim_x"] / R, 1.0 + last["u_apex_y"] / R
    return {
        "quantity": "in-plane stretch lambda at (R, 0)",
        "computed": rim,
        "reference": exact,
        "relative_error": abs(rim - exact) / exact,
        "apex_stretch": apex,
        "apex_relative_error": abs(apex - exact) / exact,
    }
