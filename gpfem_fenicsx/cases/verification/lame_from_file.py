"""A thick ring under internal pressure, its domain read from a gmsh file, against Lamé.

Objective: a domain from a file (``geometry.family = "file"``): the gmsh ``.geo`` is meshed by
gmsh, read by meshio, and its physical curves name the boundaries the loading uses.
Model: plane strain, a quarter of the ring a = 1 <= r <= b = 4 m (``data/quarter_ring.geo``,
h = 0.08 m at the bore), u_y = 0 on ``bottom``, u_x = 0 on ``left``, pressure p on ``inner``
(p/E = 1e-4: linear), Hencky, nu = 0.3.
Check: the radial displacement of the bore's particle on the x axis against
u_r(a) = (1 + nu)/E [(1 - 2 nu) A a + C/a] (``analytical.lame_thick_cylinder``), <= 1 %.
"""

from pathlib import Path

from gpfem_fenicsx.analytical import lame_thick_cylinder
from gpfem_fenicsx.case import Case, Dirichlet, Hencky, Loading, OutputSpec, Pressure
from gpfem_fenicsx.case.schema import MeshFile, PointProbe

#: the domain file, beside this script
DOMAIN = Path(__file__).resolve().parent / "data" / "quarter_ring.geo"
INNER, OUTER = 1.0, 4.0


def case() -> Case:
    return Case(
        name="lame_from_file",
        description="thick ring under internal pressure, domain from a gmsh file (Lame)",
        geometry=MeshFile(path=str(DOMAIN), boundaries=("inner", "outer", "bottom", "left")),
        material=Hencky(E=1.0e4, nu=0.3),
        loading=Loading(
            steps=2,
            dirichlet=(Dirichlet("bottom", 1, "0"), Dirichlet("left", 0, "0")),
            pressure=(Pressure("inner", "pressure * t"),),
        ),
        output=OutputSpec(point_probes=(PointProbe("bore", INNER, 0.0),)),
        parameters={"pressure": 1.0},
    )


def reference(case: Case, history: list[dict]) -> dict:
    """Lamé at the bore of the ring the file holds (its radii read from the file)."""
    import numpy as np

    from gpfem_fenicsx.geometry.from_file import read_triangulation

    m = case.material
    radius = np.hypot(*read_triangulation(Path(case.geometry.path))[0].T)
    inner, outer = float(radius.min()), float(radius.max())
    exact = float(lame_thick_cylinder(inner, outer, case.parameters["pressure"], m.E, m.nu,
                                      [inner])["u_r"][0])  # fmt: skip
    computed = history[-1]["u_bore_x"]
    return {
        "quantity": "bore radial displacement u_r(a) (m)",
        "computed": computed,
        "reference": exact,
        "relative_error": abs(computed - exact) / abs(exact),
    }
