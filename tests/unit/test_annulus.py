"""The quarter-annulus geometry: its sides are tagged on the right particles."""

import numpy as np

from gpfem_fenicsx.case import Annulus, MeshSpec
from gpfem_fenicsx.case.errors import CaseError
from gpfem_fenicsx.geometry import build_mesh


def test_annulus_sides_and_grading():
    geometry = Annulus(inner_radius=1.0, outer_radius=4.0)
    tagged = build_mesh(geometry, MeshSpec(generator="gmsh", size=1.0, size_near=0.2,
                                           near_radius=1.0))  # fmt: skip
    msh = tagged.mesh
    x = msh.geometry.x[:, :2]
    fdim = msh.topology.dim - 1
    msh.topology.create_connectivity(fdim, 0)
    f2v = msh.topology.connectivity(fdim, 0)
    checks = {"inner": lambda p: np.hypot(*p.T) - 1.0, "outer": lambda p: np.hypot(*p.T) - 4.0,
              "bottom": lambda p: p[:, 1], "left": lambda p: p[:, 0]}  # fmt: skip
    for side, distance in checks.items():
        facets = tagged.facet_tags.find(tagged.boundary_ids[side])
        assert facets.size > 0, side
        vertices = np.unique(np.concatenate([f2v.links(f) for f in facets]))
        assert np.abs(distance(x[vertices])).max() < 1e-8, side
    # the bore's arc is resolved at size_near: a quarter circle of radius 1 in about 8 pieces
    inner = tagged.facet_tags.find(tagged.boundary_ids["inner"])
    assert 6 <= inner.size <= 10
    p = x[msh.geometry.dofmaps[0]]
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]).sum()
    assert abs(area - geometry.area) < 0.02 * geometry.area  # chords cut the arcs


def test_annulus_needs_outer_beyond_inner():
    try:
        Annulus(inner_radius=2.0, outer_radius=1.0).validate()
    except CaseError as err:
        assert "outer_radius" in str(err)
    else:
        raise AssertionError("no error")
