"""Case-script keyword arguments through ``--set parameters.<name>=...``; refinement boxes."""

import textwrap

import pytest

from gpfem_fenicsx.case import CaseError, load_case

SCRIPT = """
from gpfem_fenicsx.case import Case, Hencky, Loading, MeshSpec, Rectangle, RefineBox


def case(width: float = 1.0, boxes: int = 0) -> Case:
    refine = tuple(RefineBox(0.0, 0.2, 0.8, 1.0, 0.05, 0.1) for _ in range(boxes))
    return Case(
        name="args",
        geometry=Rectangle(width=width, height=1.0),
        material=Hencky(),
        loading=Loading(),
        mesh=MeshSpec(generator="gmsh", size=0.2, refine_boxes=refine),
        parameters={"width": width, "boxes": float(boxes), "other": 1.0},
    )
"""


@pytest.fixture
def script(tmp_path):
    path = tmp_path / "args.py"
    path.write_text(textwrap.dedent(SCRIPT))
    return path


def test_parameter_naming_an_argument_rebuilds_the_case(script):
    """width is an argument of case(): the geometry follows it, not only the parameter."""
    loaded = load_case(str(script), ["parameters.width=2.5", "parameters.other=3"])
    assert loaded.case.geometry.width == 2.5
    assert loaded.case.parameters["width"] == 2.5
    assert loaded.case.parameters["other"] == 3.0  # a plain parameter is still overridden
    assert len(load_case(str(script), ["parameters.boxes=2"]).case.mesh.refine_boxes) == 2


def test_bad_argument_value_names_the_parameter(script):
    with pytest.raises(CaseError, match=r"parameters\.boxes.*expected an integer"):
        load_case(str(script), ["parameters.boxes=two"])


@pytest.mark.parametrize(
    "override, key, reason",
    [
        ("mesh.refine_boxes.0.size=0.5", "mesh.refine_boxes.0.size", "must not exceed"),
        ("mesh.refine_boxes.0.x1=-0.1", "mesh.refine_boxes.0", "x0 < x1"),
        ("mesh.refine_boxes.0.y0=2.0", "mesh.refine_boxes.0", "x0 < x1 and y0 < y1"),
        ("mesh.generator=structured", "mesh.refine_boxes.0", "need a rectangle"),
        ("mesh.refine_boxes.0.grading=-1", "mesh.refine_boxes.0.grading", ">= 0"),
    ],
)
def test_bad_refinement_box_names_key_and_reason(script, override, key, reason):
    with pytest.raises(CaseError) as err:
        load_case(str(script), ["parameters.boxes=1", override])
    assert err.value.key == key and reason in str(err.value)


def test_box_is_meshed_finer(script):
    """The box [0, 0.2] x [0.8, 1] at h = 0.05 holds most cells of the h = 0.2 square."""
    from mpi4py import MPI

    from gpfem_fenicsx.geometry import build_mesh

    coarse = load_case(str(script)).case
    fine = load_case(str(script), ["parameters.boxes=1"]).case
    counts = []
    for case in (coarse, fine):
        msh = build_mesh(case.geometry, case.mesh, MPI.COMM_SELF).mesh
        x = msh.geometry.x[msh.geometry.dofmaps[0]].mean(axis=1)
        inside = (x[:, 0] < 0.2) & (x[:, 1] > 0.8)
        counts.append((x.shape[0], int(inside.sum())))
    assert counts[1][0] > counts[0][0]
    # inside the box: about 0.04 / (0.43 * 0.05^2) = 37 cells; the coarse mesh has about 1
    assert counts[1][1] > 20 and counts[0][1] < 5
