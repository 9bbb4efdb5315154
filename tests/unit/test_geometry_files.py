"""Domains from files (gmsh .geo, meshio formats) and gmsh OCC polygons with holes."""

from __future__ import annotations

import numpy as np
import pytest

from gpfem_fenicsx.case import CaseError, load_case
from gpfem_fenicsx.geometry.from_file import read_triangulation
from tests.conftest import ROOT, run_case

GEO = ROOT / "cases" / "verification" / "data" / "quarter_ring.geo"


def test_a_geo_file_gives_p1_triangles_and_its_named_boundaries():
    points, triangles, lines, tags, names = read_triangulation(GEO)
    assert set(names) == {"inner", "outer", "bottom", "left"}
    assert triangles.shape[1] == 3 and np.all(np.isin(np.arange(len(points)), triangles))
    r = np.hypot(*points.T)
    inner = np.unique(lines[tags == names["inner"]])
    np.testing.assert_allclose(r[inner], 1.0, atol=1e-12)  # the bore's particles on r = a
    assert np.all((r > 1.0 - 1e-12) & (r < 4.0 + 1e-12))


def test_the_same_mesh_through_meshio_gives_the_same_answer(tmp_path):
    """The .geo meshed and written by meshio in gmsh's 2.2 format, then read as a plain .msh:
    the same triangles and names, so the same displacement to round-off."""
    import meshio

    points, triangles, lines, tags, names = read_triangulation(GEO)
    mesh = meshio.Mesh(np.column_stack([points, np.zeros(len(points))]),
                       [("line", lines), ("triangle", triangles)],
                       cell_data={"gmsh:physical": [tags, np.ones(len(triangles), int)],
                                  "gmsh:geometrical": [tags, np.ones(len(triangles), int)]},
                       field_data={k: np.array([v, 1]) for k, v in names.items()})  # fmt: skip
    target = tmp_path / "ring.msh"
    meshio.write(target, mesh, file_format="gmsh22", binary=False)
    a = run_case("verification/lame_from_file", tmp_path / "geo")
    b = run_case("verification/lame_from_file", tmp_path / "msh", [f"geometry.path={target}"])
    assert a.exit_code == b.exit_code == 0
    assert b.history[-1]["u_bore_x"] == pytest.approx(a.history[-1]["u_bore_x"], rel=1e-9)


def test_bad_mesh_files_and_names_are_one_line_errors(tmp_path):
    with pytest.raises(CaseError) as err:
        load_case("verification/lame_from_file", [f"geometry.path={tmp_path / 'none.msh'}"])
    assert err.value.key == "geometry.path" and "does not exist" in err.value.reason
    bad = tmp_path / "bad.msh"
    bad.write_text("not a mesh\n")
    with pytest.raises(CaseError) as err:
        load_case("verification/lame_from_file", [f"geometry.path={bad}"])
    assert err.value.key == "geometry.path" and "cannot read" in err.value.reason
    with pytest.raises(CaseError) as err:  # a boundary the file does not name
        run_case("verification/lame_from_file", tmp_path / "r",
                 ["geometry.boundaries.3=side", "loading.dirichlet.1.boundary=side"])
    assert err.value.key == "geometry.boundaries" and "'side'" in err.value.reason


@pytest.mark.parametrize(("changes", "key", "message"), [
    ({"vertices": (0, 0, 0, 1, 1, 1, 1, 0)}, "geometry.vertices", "counter-clockwise"),
    ({"holes": (19.5, 0, 1)}, "geometry.holes", "inside"),
    ({"sides": ("a", "b")}, "geometry.sides", "each of the 4 sides"),
    ({"sides": ("a", "a", "b", "c")}, "geometry.sides", "must differ"),
])  # fmt: skip
def test_a_bad_polygon_names_the_key(changes, key, message):
    from dataclasses import replace

    from gpfem_fenicsx.case.schema import Polygon

    plate = Polygon(vertices=(-20, -20, 20, -20, 20, 20, -20, 20), holes=(0, 0, 1))
    with pytest.raises(CaseError) as err:
        replace(plate, **changes).validate()
    assert err.value.key == key and message in err.value.reason
    with pytest.raises(CaseError, match=r"geometry\.holes"):  # the case's derived keys
        load_case("verification/cavity_in_a_plate", ["geometry.holes=0, 0, 2"])


@pytest.mark.parametrize("angle", [90.0, 200.0, 360.0])
def test_a_disk_is_meshed_on_its_circle_with_its_named_boundaries(angle):
    """The arc's particles lie on r = R to round-off, the straight sides on their rays, and the
    polygonal area is short of the sector's by at most the segments cut off by chords of at
    most h: sum c^3 / (12 R) <= phi R h^2 / 12, a fraction h^2 / (6 R^2) of the area."""
    from gpfem_fenicsx.compat import MPI

    from gpfem_fenicsx.case import Disk, MeshSpec
    from gpfem_fenicsx.geometry import build_mesh
    from gpfem_fenicsx.particles.geometry import signed_areas

    disk, size = Disk(radius=2.0, angle=angle), 0.2
    tagged = build_mesh(disk, MeshSpec(size=size), MPI.COMM_SELF)
    msh = tagged.mesh
    x, cells = msh.geometry.x[:, :2], np.asarray(msh.geometry.dofmaps[0])
    assert set(tagged.boundary_ids) == set(disk.boundaries)
    assert set(disk.boundaries) == ({"arc"} if angle == 360.0 else {"arc", "start", "end"})
    msh.topology.create_connectivity(1, 0)
    edges = msh.topology.connectivity(1, 0)
    for name, tag in tagged.boundary_ids.items():
        facets = tagged.facet_tags.find(tag)
        assert facets.size > 0, name
        nodes = np.unique(np.concatenate([edges.links(f) for f in facets]))
        p = x[nodes]
        if name == "arc":
            np.testing.assert_allclose(np.hypot(*p.T), disk.radius, rtol=1e-12)
        else:
            phi = 0.0 if name == "start" else np.radians(angle)
            distance = p[:, 0] * np.sin(phi) - p[:, 1] * np.cos(phi)
            np.testing.assert_allclose(distance, 0.0, atol=1e-12)
    area = np.abs(signed_areas(x, cells)).sum()
    assert 0.0 < disk.area - area <= disk.area * size**2 / (6 * disk.radius**2)
    assert disk.x_range[1] == disk.radius and disk.y0 <= 0.0


def test_a_bad_disk_names_the_key():
    from gpfem_fenicsx.case.schema import Disk

    for changes, key in (({"radius": 0.0}, "geometry.radius"),
                         ({"angle": 400.0}, "geometry.angle")):
        with pytest.raises(CaseError) as err:
            Disk(**changes).validate()
        assert err.value.key == key and "\n" not in str(err.value)
