"""Particle manager on arrays (rank 0 work): triangulation, adaptivity, history transfer."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gpfem_fenicsx.case.schema import RemeshingSpec
from gpfem_fenicsx.particles import (
    AdaptSettings,
    GaussField,
    NodalField,
    NodeCloud,
    ParticleManager,
    ParticleState,
    RemeshError,
    RemeshSettings,
    transfer_cell_data,
)
from gpfem_fenicsx.particles.geometry import (
    boundary_edges,
    cell_angles,
    minimum_angles,
    orient_counter_clockwise,
    polygon_area,
    signed_areas,
)
from gpfem_fenicsx.particles.manager import initial_sizes
from gpfem_fenicsx.particles.slivers import Cavity, clean_slivers
from gpfem_fenicsx.particles.triangulate import cavity_triangulation, constrained_triangulation

CENTROID = np.array([[1.0 / 3.0, 1.0 / 3.0]])


def remesh_settings(**keys) -> RemeshSettings:
    """The particle manager's settings of ``remeshing`` keys (the rest at their defaults);
    ``nominal_step`` is the load factor of a nominal step."""
    nominal_step = keys.pop("nominal_step", 0.0)
    return RemeshSettings.of(RemeshingSpec(**keys), nominal_step=nominal_step)


def _remove_slivers(points, kept_cells, kept, cavity, boundary, nodal, sliver_angle, tags=None,
                    passes=32, clearance=0.3):  # fmt: skip
    """``slivers.clean_slivers`` of a Cavity of these arrays: (points, kept_cells, kept,
    cavity, boundary, nodal, removed, tags) after the cleaning."""
    tags = np.zeros(boundary.shape[0], dtype=np.int64) if tags is None else np.asarray(tags)
    out = clean_slivers(Cavity(points, kept_cells, kept, cavity, boundary, tags, nodal),
                        sliver_angle, passes, clearance)  # fmt: skip
    return (out.points, out.kept_cells, out.kept, out.cavity, out.boundary, out.nodal,
            out.removed, out.tags)  # fmt: skip


def adapt_settings(**keys) -> AdaptSettings:
    """The adaptation thresholds of ``remeshing`` keys (the rest at their defaults)."""
    return remesh_settings(**keys).adapt


def structured(nx: int, ny: int, width=1.0, height=1.0, jitter=0.0, seed=0):
    """Right-diagonal structured triangulation of a rectangle, interior nodes jittered."""
    x, y = np.meshgrid(np.linspace(0, width, nx + 1), np.linspace(0, height, ny + 1))
    pts = np.stack([x.ravel(), y.ravel()], 1)
    if jitter:
        rng = np.random.default_rng(seed)
        inner = (pts[:, 0] > 0) & (pts[:, 0] < width) & (pts[:, 1] > 0) & (pts[:, 1] < height)
        pts[inner] += jitter * rng.uniform(-1, 1, (inner.sum(), 2)) * min(width / nx, height / ny)
    idx = np.arange((nx + 1) * (ny + 1)).reshape(ny + 1, nx + 1)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    cells = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    return pts, orient_counter_clockwise(pts, cells)


def deform(pts):
    """A smooth large deformation with a curved top surface."""
    x, y = pts[:, 0], pts[:, 1]
    return np.stack([x + 0.2 * x * y**2, y - 0.15 * np.sin(np.pi * x) * y], 1)


def cloud_of(pts, cells, initial_size=None, **cell_data):
    """A cloud whose state holds the nodal field "value" = x^2 + y and ``cell_data``."""
    boundary = boundary_edges(cells)
    cloud = NodeCloud(pts, cells, boundary, np.ones(boundary.shape[0], np.int32))
    sizes = initial_sizes(cloud) if initial_size is None else np.full(pts.shape[0], initial_size)
    cloud.state = ParticleState(
        reference=pts.copy(), total_displacement=np.zeros_like(pts), initial_size=sizes,
        unknowns=(NodalField("value", pts[:, 0] ** 2 + pts[:, 1]),),
        material=tuple(GaussField(name, values) for name, values in cell_data.items()),
    )  # fmt: skip
    return cloud


def test_constrained_triangulation_keeps_a_nonconvex_boundary():
    """An L-shaped domain: no cell outside, area exact, every boundary edge kept."""
    pts, cells = structured(8, 8)
    centre = pts[cells].mean(axis=1)
    cells = cells[~((centre[:, 0] > 0.5) & (centre[:, 1] > 0.5))]  # remove a quadrant
    used = np.unique(cells)
    renumber = np.full(pts.shape[0], -1)
    renumber[used] = np.arange(used.size)
    pts, cells = pts[used], renumber[cells]
    boundary = boundary_edges(cells)
    new = constrained_triangulation(pts, boundary)
    assert np.all(signed_areas(pts, new) > 0)
    assert abs(signed_areas(pts, new).sum() - 0.75) < 1e-14
    assert abs(polygon_area(pts, boundary) - 0.75) < 1e-14
    assert set(map(tuple, boundary_edges(new))) == set(map(tuple, boundary))


def test_remesh_of_a_deformed_mesh_keeps_area_and_nodal_fields():
    """No adaptation: the same particles, the area to round-off, nodal values unchanged."""
    pts, cells = structured(12, 10, jitter=0.3)
    pts = deform(pts)
    cloud = cloud_of(pts, cells, state=np.ones((cells.shape[0], 1, 1)))
    settings = remesh_settings(remove_fraction=0.0, boundary_clearance=0.0,
                                                  sliver_angle=0.0)  # fmt: skip
    new, report = ParticleManager(settings).remesh(
        cloud, CENTROID, np.zeros(cells.shape[0]), np.zeros(pts.shape[0], bool)
    )
    assert new.num_points == cloud.num_points
    np.testing.assert_array_equal(new.points, cloud.points)
    np.testing.assert_array_equal(new.state.unknown("value"), cloud.state.unknown("value"))
    assert abs(report.area_change) < 1e-14
    # Delaunay on the same particles improves the smallest angle
    assert report.min_angle_after >= report.min_angle_before - 1e-12


def test_adaptation_inserts_in_yielding_cells_and_interpolates_nodal_values():
    pts, cells = structured(8, 8)
    cloud = cloud_of(pts, cells)
    centre = pts[cells].mean(axis=1)
    indicator = np.where(np.hypot(centre[:, 0] - 0.5, centre[:, 1] - 1.0) < 0.45, 1.0, 0.0)
    settings = remesh_settings(min_size=0.125 / 3.0, refine_threshold=0.5,
                                                  max_nodes=100)  # fmt: skip
    new, report = ParticleManager(settings).remesh(
        cloud, CENTROID, indicator, np.zeros(pts.shape[0], bool)
    )
    assert report.inserted == 100 - 81
    assert new.num_points == 100  # the node budget
    assert abs(report.area_change) < 1e-14
    # new particles carry the linear interpolation of x^2 + y: within its curvature error
    x, y = new.points[:, 0], new.points[:, 1]
    err = np.abs(new.state.unknown("value") - (x**2 + y))
    assert err[:81].max() == 0.0 and err.max() < 0.125**2 / 3


def test_an_early_remesh_refines_the_zone_a_regular_one_would():
    """The refinement indicator is the plastic increment since the last remesh scaled to the
    nominal interval (``every`` nominal steps): a zone yielding at a steady 2e-3 per nominal
    step (threshold 5e-3, so 8e-3 over the regular 4 steps) refines the same cells when the
    remesh comes after 1 step (a distortion trigger) as after 4.  The raw increment after 1
    step (2e-3) refined nothing, and the zone was coarsened back to the elastic size."""
    pts, cells = structured(8, 8)
    centre = pts[cells].mean(axis=1)
    rate = np.where(np.hypot(centre[:, 0] - 0.5, centre[:, 1] - 1.0) < 0.45, 2e-3, 0.0)
    settings = remesh_settings(every=4, nominal_step=0.01, min_size=0.125 / 3.0,
                               refine_threshold=5e-3)
    inserted = []
    for steps in (4, 1):
        manager = ParticleManager(settings)
        manager.last_load_factor = 0.2
        indicator = manager.refinement_indicator(rate * steps, 0.2 + 0.01 * steps)
        _, report = manager.remesh(cloud_of(pts, cells), CENTROID, indicator,
                                   np.zeros(pts.shape[0], bool))  # fmt: skip
        inserted.append(report.inserted)
    assert inserted[0] > 0
    assert inserted[1] == inserted[0]


def test_adaptation_removes_crowded_particles_and_merges_straight_boundaries():
    """A cloud twice as fine as its target size loses particles, keeps its corners and area."""
    pts, cells = structured(16, 16)
    cloud = cloud_of(pts, cells, initial_size=0.25)  # coarsen: the target is 4x the spacing
    settings = remesh_settings(remove_fraction=0.5, boundary_angle=1.0)
    manager, new, counts = ParticleManager(settings), cloud, [cloud.num_points]
    for _ in range(4):  # one pass never removes two neighbours: coarsening takes a few
        new, report = manager.remesh(new, CENTROID, np.zeros(new.num_cells),
                                     np.zeros(new.num_points, bool))  # fmt: skip
        assert abs(report.area_change) < 1e-14  # straight sides: merging keeps the area
        counts.append(new.num_points)
    assert np.all(np.diff(counts) < 0) and counts[-1] < 0.4 * counts[0], counts
    corners = [(0, 0), (1, 0), (1, 1), (0, 1)]
    for c in corners:
        assert np.min(np.hypot(*(new.points - c).T)) == 0.0
    assert minimum_angles(new.points, new.cells).min() > 10.0


def _fields(pts, cells, fn):
    centre = pts[cells].mean(axis=1)
    return fn(centre[:, 0], centre[:, 1])[:, None, None]


@pytest.mark.parametrize("mapping", ["least-squares"])
def test_least_squares_transfer_is_exact_for_linear_fields(mapping):
    pts, cells = structured(10, 10, jitter=0.3)
    new_pts, new_cells = structured(7, 9, jitter=0.25, seed=3)

    def linear(x, y):
        return 2.0 + 3.0 * x - 1.5 * y

    out, outside = transfer_cell_data(pts, cells, new_pts, new_cells, CENTROID,
                                      {"f": _fields(pts, cells, linear)}, {}, mapping)  # fmt: skip
    np.testing.assert_allclose(out["f"], _fields(new_pts, new_cells, linear), atol=1e-12)
    assert outside == 0


def _transfer_error(mapping, n):
    pts, cells = structured(n, n, jitter=0.2)
    new_pts, new_cells = structured(n + 3, n + 1, jitter=0.2, seed=5)

    def smooth(x, y):
        return np.sin(2.0 * x) * np.cos(1.5 * y)

    out, _ = transfer_cell_data(pts, cells, new_pts, new_cells, CENTROID,
                                {"f": _fields(pts, cells, smooth)}, {}, mapping)  # fmt: skip
    return np.sqrt(np.mean((out["f"] - _fields(new_pts, new_cells, smooth)) ** 2))


@pytest.mark.parametrize(("mapping", "order"), [("centroid", 1.0), ("least-squares", 2.0)])
def test_transfer_of_a_smooth_field_converges_at_its_order(mapping, order):
    """RMS error on h = 1/8 .. 1/32: centroid O(h), least squares O(h^2) (fitted, +-0.3)."""
    sizes = np.array([8, 16, 32])
    errors = np.array([_transfer_error(mapping, n) for n in sizes])
    fitted = -np.polyfit(np.log(1.0 / sizes), np.log(errors), 1)[0] * -1
    assert abs(fitted - order) < 0.3, (errors, fitted)


def test_tensor_transfer_keeps_b_e_symmetric_positive_definite():
    """Log-Euclidean least squares of a strongly varying b^e: SPD everywhere, exact if uniform."""
    pts, cells = structured(10, 10, jitter=0.3)
    new_pts, new_cells = structured(9, 11, jitter=0.3, seed=7)
    centre = pts[cells].mean(axis=1)
    stretch = np.exp(3.0 * np.sin(4.0 * centre[:, 0]))  # eigenvalues over e^-3 .. e^3
    angle = 3.0 * centre[:, 1]
    c, s = np.cos(angle), np.sin(angle)
    be = np.stack([c * c * stretch + s * s / stretch, s * s * stretch + c * c / stretch,
                   c * s * (stretch - 1.0 / stretch), np.exp(centre[:, 1])], 1)  # fmt: skip
    out, _ = transfer_cell_data(pts, cells, new_pts, new_cells, CENTROID,
                                {"be": be[:, None, :]}, {"be": "tensor"},
                                "least-squares")  # fmt: skip
    b = out["be"][:, 0]
    assert np.all(b[:, 0] > 0) and np.all(b[:, 0] * b[:, 1] - b[:, 2] ** 2 > 0)
    assert np.all(b[:, 3] > 0)
    uniform = np.tile([[2.0, 0.7, 0.4, 1.3]], (cells.shape[0], 1))[:, None, :]
    out, _ = transfer_cell_data(pts, cells, new_pts, new_cells, CENTROID, {"be": uniform},
                                {"be": "tensor"}, "least-squares")  # fmt: skip
    np.testing.assert_allclose(out["be"][:, 0], np.tile(uniform[0, 0], (new_cells.shape[0], 1)),
                               rtol=1e-12)  # fmt: skip


def test_points_outside_the_old_mesh_take_the_nearest_cell():
    pts, cells = structured(4, 4)
    query_pts, query_cells = structured(4, 4, width=1.2)  # sticks out by 0.2
    field = _fields(pts, cells, lambda x, y: x)
    out, outside = transfer_cell_data(pts, cells, query_pts, query_cells, CENTROID,
                                      {"f": field}, {}, "centroid")  # fmt: skip
    assert outside > 0
    assert np.all(np.isfinite(out["f"]))
    assert out["f"].max() == field.max()  # the last column of old cells


def test_transfer_to_no_cells_is_empty():
    pts, cells = structured(3, 3)
    out, outside = transfer_cell_data(pts, cells, pts, np.empty((0, 3), np.int64), CENTROID,
                                      {"f": np.ones((cells.shape[0], 1, 2))}, {},
                                      "least-squares")  # fmt: skip
    assert out["f"].shape == (0, 1, 2) and outside == 0


def test_shape_quality_trigger():
    """q = 4 sqrt(3) A / sum l^2 is 1 for an equilateral cell; the trigger fires below
    min_quality and not again until the quality falls 10 % under what the remesh reached."""
    from gpfem_fenicsx.particles.geometry import shape_quality

    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, np.sqrt(3.0) / 2]])
    assert shape_quality(tri, np.array([[0, 1, 2]]))[0] == pytest.approx(1.0, abs=1e-15)
    flat = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.01]])
    assert shape_quality(flat, np.array([[0, 1, 2]]))[0] == pytest.approx(
        4 * np.sqrt(3) * 0.005 / (1.0 + 2 * (0.25 + 1e-4)), rel=1e-12
    )
    manager = ParticleManager(remesh_settings(min_quality=0.3))
    assert manager.due(1, 30.0, 0.5) is None
    assert manager.due(1, 30.0, 0.2) == "quality"
    manager.quality_after_last = 0.25
    assert manager.due(2, 30.0, 0.24) is None and manager.due(2, 30.0, 0.2) == "quality"


def test_sliver_left_by_the_triangulation_loses_its_obtuse_interior_particle():
    """A particle almost on a boundary edge makes a sliver; the cleanup removes that particle
    (not the boundary ones), re-triangulates, keeps the area and the other nodal values."""

    ring = np.array([[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1], [0.5, 1], [0, 1], [0, 0.5]],
                    dtype=float)  # fmt: skip
    pts = np.vstack([ring, [[0.5, 0.5], [0.25, 0.01]]])
    boundary = np.stack([np.arange(8), (np.arange(8) + 1) % 8], 1)
    cavity = constrained_triangulation(pts, boundary)
    assert cell_angles(pts, cavity).min() < 5.0  # the sliver is there
    values = pts[:, 0] + 2 * pts[:, 1]
    empty = np.zeros((0, 3), dtype=np.int64)
    new_pts, _, kept, cavity, new_boundary, nodal, removed, _ = _remove_slivers(
        pts, np.zeros(0, dtype=np.int64), empty, cavity, boundary,
        [values[:, None]], sliver_angle=10.0,
    )  # fmt: skip
    cells = np.vstack([kept, cavity])
    assert removed == 1 and new_pts.shape[0] == 9
    assert not np.any(np.all(new_pts == [0.25, 0.01], axis=1))
    assert cell_angles(new_pts, cells).min() >= 10.0
    assert abs(signed_areas(new_pts, cells).sum() - 1.0) < 1e-14
    np.testing.assert_array_equal(nodal[0][:, 0], values[:9])
    np.testing.assert_array_equal(new_pts[new_boundary], pts[boundary])


def test_flat_ear_at_a_tag_change_releases_the_kept_cell_across_it():
    """A boundary particle (almost) on the segment of its neighbours, where two tagged sides
    meet, with a kept cell across: the ear cannot be merged (the tag changes), so the kept
    cell joins the cavity and the particle is connected inward: no sliver, area kept."""

    pts = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, -1e-6]], dtype=float)
    boundary = np.array([[0, 4], [4, 1], [1, 2], [2, 3], [3, 0]])
    kept = np.array([[0, 1, 2], [0, 2, 3]])
    cavity = cavity_triangulation(pts, kept, boundary)
    assert cell_angles(pts, cavity).min() < 1e-3  # the ear
    tags = np.array([1, 2, 2, 2, 2])  # the side changes at particle 4
    new_pts, kept_cells, kept, cavity, _, _, removed, _ = _remove_slivers(
        pts, np.array([7, 8]), kept, cavity, boundary, [pts[:, :1]], sliver_angle=5.0,
        tags=tags,
    )  # fmt: skip
    cells = np.vstack([kept, cavity])
    assert removed == 0 and new_pts.shape[0] == 5
    np.testing.assert_array_equal(kept_cells, [8])  # cell 7 (across the ear) was released
    assert cell_angles(new_pts, cells).min() > 18.0
    assert abs(signed_areas(new_pts, cells).sum() - (1 + 5e-7)) < 1e-14


def test_flat_ear_at_a_tag_change_is_flipped():
    """The triangulator's flat ear (v, a, b), v on a-b at a tag change, against a cavity
    cell: the cleanup flips a-b so that v connects to the particle across it: no sliver,
    same area, no particle lost."""

    pts = np.array([[0, 0], [1, 0], [0.5, -1e-7], [0.5, 1]], dtype=float)
    boundary = np.array([[0, 2], [2, 1], [1, 3], [3, 0]])
    cavity = np.array([[2, 1, 0], [3, 0, 1]])  # the ear and the cell across its long edge
    empty = np.zeros((0, 3), dtype=np.int64)
    new_pts, _, _, cavity, _, _, removed, _ = _remove_slivers(
        pts, np.zeros(0, dtype=np.int64), empty, cavity, boundary, [pts[:, :1]],
        sliver_angle=10.0, tags=np.array([1, 2, 2, 2]),
    )  # fmt: skip
    assert removed == 0 and new_pts.shape[0] == 4
    assert cell_angles(new_pts, cavity).min() > 26.0
    assert np.all(signed_areas(new_pts, cavity) > 0)
    assert abs(signed_areas(new_pts, cavity).sum() - (0.5 + 5e-8)) < 1e-14


def test_flat_ear_on_a_straight_side_is_merged():
    """The sampler's sample top: two particles inserted on one straight boundary edge, the
    triangulator closed the three collinear ones into a 1e-6 deg ear.  The middle particle is
    dropped and its two edges merged (same tag): no sliver, tags follow, nodal rows kept."""

    pts = np.array([[0, 0], [1, 0], [0.5, -1e-7], [0.5, 1]], dtype=float)
    boundary = np.array([[0, 2], [2, 1], [1, 3], [3, 0]])
    tags = np.array([5, 5, 6, 7])
    cavity = np.array([[2, 1, 0], [3, 0, 1]])
    values = pts[:, 0] + 3 * pts[:, 1]
    empty = np.zeros((0, 3), dtype=np.int64)
    new_pts, _, _, cavity, new_boundary, nodal, removed, new_tags = _remove_slivers(
        pts, np.zeros(0, dtype=np.int64), empty, cavity, boundary, [values[:, None]],
        sliver_angle=10.0, tags=tags,
    )  # fmt: skip
    assert removed == 1 and new_pts.shape[0] == 3
    np.testing.assert_array_equal(new_boundary, [[0, 1], [1, 2], [2, 0]])
    np.testing.assert_array_equal(new_tags, [5, 6, 7])
    np.testing.assert_array_equal(nodal[0][:, 0], values[[0, 1, 3]])
    assert cavity.shape[0] == 1 and cell_angles(new_pts, cavity).min() > 53.0


def test_fan_of_slivers_under_a_finely_split_surface_is_coarsened_once():
    """A straight surface split into 20 edges over an empty interior triangulates into fans
    of 3 deg slivers (the piston sampler's heaving surface).  One pass merges every other
    straight-stretch particle (never two neighbours: no long edge appears), the smallest
    angle doubles, the area is unchanged and the sides' tags follow."""

    top = [[1 - 0.05 * i, 0.0] for i in range(21)]
    pts = np.array([[0, -0.4], [1, -0.4], *top], dtype=float)
    n = pts.shape[0]
    boundary = np.stack([np.arange(n), (np.arange(n) + 1) % n], 1)
    tags = np.array([1, 2] + [3] * 20 + [4])
    cavity = constrained_triangulation(pts, boundary)
    assert cell_angles(pts, cavity).min() < 3.0
    new_pts, _, _, cavity, new_boundary, _, removed, new_tags = _remove_slivers(
        pts, np.zeros(0, dtype=np.int64), np.zeros((0, 3), dtype=np.int64), cavity, boundary,
        [pts[:, :1]], sliver_angle=10.0, tags=tags,
    )  # fmt: skip
    assert removed == 10 and new_pts.shape[0] == 13
    assert cell_angles(new_pts, cavity).min() > 6.0
    assert abs(signed_areas(new_pts, cavity).sum() - 0.4) < 1e-14
    lengths = np.linalg.norm(new_pts[new_boundary[:, 1]] - new_pts[new_boundary[:, 0]], axis=1)
    assert lengths[new_tags == 3].max() <= 0.1 + 1e-12  # at most two old edges in one
    np.testing.assert_array_equal(np.unique(new_tags), [1, 2, 3, 4])


def test_coincident_boundary_particles_are_merged():
    """Two boundary particles pushed onto one spot (the piston sampler: both onto the tip's
    corner) make a zero-length boundary edge and a 0 deg cell; the second is dropped, its
    edges merged, and the rest is re-triangulated without a sliver."""

    pts = np.array([[0, 0], [1, 0], [1, 1], [1, 1 + 1e-12], [0, 1], [0.5, 0.5]], dtype=float)
    boundary = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [4, 0]])
    tags = np.array([1, 2, 2, 3, 4])
    cavity = np.array([[0, 1, 5], [1, 2, 5], [2, 3, 5], [3, 4, 5], [4, 0, 5]])
    new_pts, _, _, cavity, new_boundary, nodal, removed, new_tags = _remove_slivers(
        pts, np.zeros(0, dtype=np.int64), np.zeros((0, 3), dtype=np.int64), cavity, boundary,
        [pts[:, :1]], sliver_angle=10.0, tags=tags,
    )  # fmt: skip
    assert removed == 1 and new_pts.shape[0] == 5
    np.testing.assert_array_equal(new_boundary, [[0, 1], [1, 2], [2, 3], [3, 0]])
    np.testing.assert_array_equal(new_tags, [1, 2, 3, 4])
    np.testing.assert_array_equal(nodal[0][:, 0], pts[[0, 1, 2, 4, 5], 0])
    assert cell_angles(new_pts, cavity).min() > 40.0
    assert abs(signed_areas(new_pts, cavity).sum() - 1.0) < 1e-12


def test_long_boundary_edge_across_a_body_is_split_onto_its_surface():
    """With ``project`` the stretched top edge is split and its new particles are the
    projections of the chord points (here onto y <= 0.95): the soil wraps the tool.  The
    top row is 1/8 deep, so the interior allows the 5 pieces (``interior_piece_limit``)."""
    from gpfem_fenicsx.particles.adapt import adapt

    pts, cells = structured(2, 8)
    target = np.full(pts.shape[0], 0.1)
    boundary = boundary_edges(cells)

    def project(p):
        return np.stack([p[:, 0], np.minimum(p[:, 1], 0.95)], 1)

    def refuse(p):
        return p[:, 1] > 0.95

    settings = adapt_settings(min_size=0.1, remove_fraction=0.0, boundary_clearance=0.0)
    args = (pts, cells, boundary, np.ones(boundary.shape[0], np.int32), target,
            np.zeros(cells.shape[0]), np.zeros(pts.shape[0], bool), settings)  # fmt: skip
    wrapped = adapt(*args, refuse, project)
    top = wrapped.new_points[np.isclose(wrapped.new_points[:, 1], 0.95)]
    assert top.shape[0] == 8  # the two top edges (length 0.5) in 5 pieces each: 4 + 4
    assert np.all(wrapped.new_points[:, 1] <= 0.95 + 1e-15)
    refused = adapt(*args, refuse)  # without projection such edges are not split
    assert not np.any(np.isclose(refused.new_points[:, 1], 1.0))


def test_interior_particle_on_a_boundary_edge_is_dropped():
    """A particle 1e-13 off a boundary edge blocks its recovery: the blocker is found, and it
    is removed from the plan (an old particle: kept no longer; its cells re-triangulated)."""
    import numpy as np

    from gpfem_fenicsx.particles.adapt import Adaptation
    from gpfem_fenicsx.particles.manager import _drop_from_plan, _edge_blocker
    from gpfem_fenicsx.particles.triangulate import TriangulationError

    points = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 1e-13]], dtype=float)
    boundary = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    err = TriangulationError("edge (0, 1) missing", edge=(0, 1))
    assert _edge_blocker(points, boundary, err) == 4
    assert _edge_blocker(points, boundary, TriangulationError("other")) is None
    # a boundary particle near the edge means the boundary folds: no repair
    assert _edge_blocker(points, np.vstack([boundary, [[4, 0]]]), err) is None
    cells = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    plan = Adaptation(keep=np.ones(5, bool), new_points=np.zeros((0, 2)),
                      interpolation=None, boundary=boundary, boundary_tags=np.zeros(4),
                      touched=np.zeros(4, bool))  # fmt: skip
    _drop_from_plan(plan, cells, 5, np.arange(5), 4)
    assert not plan.keep[4] and plan.keep[:4].all() and plan.touched.all()


def test_projection_onto_existing_particles_is_refused():
    """A split whose projected particles would land on a particle already on the body's face
    (or fold back along the chord) is not made: the boundary stays a simple path."""
    from scipy.spatial import cKDTree

    from gpfem_fenicsx.particles.adapt import _clean_wrap

    points = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, -0.2]])
    tree = cKDTree(points)
    assert _clean_wrap(points, 0, 1, np.array([[0.25, -0.1], [0.75, -0.1]]), tree)
    # a projected particle on top of particle 2
    assert not _clean_wrap(points, 0, 1, np.array([[0.5, -0.19]]), tree)
    # projected particles out of order along the chord
    assert not _clean_wrap(points, 0, 1, np.array([[0.7, -0.1], [0.3, -0.1]]), tree)


def test_particles_deep_inside_a_body_are_removed():
    """A deep interior particle is dropped; a deep boundary particle is merged out of the
    contour whatever its turn angle (its two edges become one)."""
    from gpfem_fenicsx.particles.adapt import adapt

    pts, cells = structured(4, 4)
    n = pts.shape[0]
    boundary = boundary_edges(cells)
    target = np.full(n, 0.25)
    settings = adapt_settings(min_size=0.0, remove_fraction=0.0, boundary_clearance=0.0,
                              sliver_angle=0.0)  # fmt: skip
    interior = int(np.argmin(np.hypot(pts[:, 0] - 0.5, pts[:, 1] - 0.5)))
    corner = int(np.argmin(np.hypot(pts[:, 0] - 1.0, pts[:, 1] - 1.0)))  # a 90 deg turn
    deep = np.zeros(n, bool)
    deep[[interior, corner]] = True
    args = (pts, cells, boundary, np.ones(boundary.shape[0], np.int32), target,
            np.zeros(cells.shape[0]), np.zeros(n, bool), settings)  # fmt: skip
    plan = adapt(*args, deep=deep)
    assert not plan.keep[interior] and not plan.keep[corner]
    assert plan.keep.sum() == n - 2
    assert not np.isin(corner, plan.boundary)
    assert plan.boundary.shape[0] == boundary.shape[0] - 1
    assert adapt(*args).keep.all()  # nothing goes without the mask


def test_a_particle_left_in_no_cell_is_refused():
    """An interior particle carried outside the contour would be in no cell of the new mesh
    (and break the mesh distribution): the remesh raises RemeshError, so the run keeps its
    mesh, instead of handing such a cloud on."""
    pts, cells = structured(4, 4)
    centre = np.flatnonzero(np.all(np.isclose(pts, [0.5, 0.5]), axis=1))[0]
    pts[centre] = [0.5, 1.3]  # above the top side
    settings = remesh_settings(remove_fraction=0.0, boundary_clearance=0.0,
                                                  sliver_angle=0.0)  # fmt: skip
    with pytest.raises(RemeshError, match="in no cell"):
        ParticleManager(settings).remesh(
            cloud_of(pts, cells),
            CENTROID,
            np.zeros(cells.shape[0]),
            np.zeros(pts.shape[0], bool),
        )


def _tip_contact():
    """A tool whose corner pokes 0.15 (0.6 of the spacing) down through the top side of the
    unit square between the particles at x = 0.25 and 0.5: (the corner, the tool as the
    remesher sees it (``particles.bodies.Bodies``: BodySet's geometry queries))."""
    from gpfem_fenicsx.contact.bodies import BodySet
    from gpfem_fenicsx.contact.rigid_body import ConvexPart, RigidBody

    tip = ConvexPart(np.array([[0.375, 0.85], [0.45, 1.2], [0.3, 1.2]]))

    class Tool:
        bodies = (RigidBody("tool", (tip,)),)
        previous_offsets = (np.zeros(2),)
        penetration_depths = BodySet.penetration_depths
        project_outside = BodySet.project_outside
        wrap_paths = BodySet.wrap_paths

    return tip, Tool()


def test_a_tool_corner_between_two_boundary_particles_is_wrapped():
    """The corner is narrower than the particle spacing, so the nodal contact never sees it:
    the chord it protrudes through gets a particle at the corner, and the remeshed soil goes
    round it.  Its area falls by exactly the triangle (0.25, 1), (0.375, 0.85), (0.5, 1),
    0.01875, and no cell overlaps the tool."""
    pts, cells = structured(4, 4)
    tip, tool = _tip_contact()
    settings = remesh_settings(remove_fraction=0.0, boundary_clearance=0.0,
                                                  sliver_angle=0.0)  # fmt: skip
    unwrapped = replace(settings, adapt=replace(settings.adapt, wrap_bodies=False))
    args = (cloud_of(pts, cells), CENTROID, np.zeros(cells.shape[0]),
            np.zeros(pts.shape[0], bool))  # fmt: skip
    new, _ = ParticleManager(settings).remesh(*args, bodies=tool)
    assert np.any(np.all(np.isclose(new.points, [0.375, 0.85]), axis=1))
    area = polygon_area(new.points, new.boundary)
    assert abs(area - (1.0 - 0.01875)) < 1e-12
    centroids = new.points[new.cells].mean(axis=1)
    assert np.all(tip.penetration(centroids, (0.0, 0.0))[0] == 0.0)
    # without the wrap (remeshing.wrap_bodies = false) the chord stays and the tool's corner
    # lies inside a cell
    old, _ = ParticleManager(unwrapped).remesh(*args, bodies=tool)
    assert abs(polygon_area(old.points, old.boundary) - 1.0) < 1e-12


def test_only_chords_a_tool_protrudes_through_are_wrapped():
    """wrap_paths returns the outline on the soil side (from a's end to b's) for the chord
    across the corner, none for a chord beside the tool or along its face; a protrusion below
    ``wrap_tolerance`` of the target size is left to the nodal contact."""
    from gpfem_fenicsx.particles.adapt import _wrapped_chords

    _, tool = _tip_contact()
    wrap = tool.wrap_paths
    starts = np.array([[0.5, 1.0], [0.75, 1.0], [0.45, 1.2]])
    ends = np.array([[0.25, 1.0], [0.5, 1.0], [0.3, 1.2]])
    found = wrap(starts, ends)
    assert [i for i, _, _ in found] == [0]
    _, path, protrusion = found[0]
    half_width = 0.075 * 0.15 / 0.35  # of the corner where it crosses y = 1
    expected = [[0.375 + half_width, 1.0], [0.375, 0.85], [0.375 - half_width, 1.0]]
    np.testing.assert_allclose(path, expected, atol=1e-12)
    assert protrusion == pytest.approx(0.15)
    points = np.vstack([starts, ends])
    boundary = np.array([[0, 3]])
    none = np.zeros(points.shape[0], bool)
    kept = _wrapped_chords(points, boundary, np.array([0.25]), none, none.copy(), wrap, 0.5)
    np.testing.assert_allclose(kept[0][1], [[0.375, 0.85]], atol=1e-12)
    assert not _wrapped_chords(points, boundary, np.array([0.35]), none, none.copy(), wrap, 0.5)


def test_graded_split_pieces_grow_geometrically_between_the_two_targets():
    """N = L ln(h_b / h_a) / (h_b - h_a) pieces whose sizes form a geometric progression
    summing to L; the first is h_a's size, the last h_b's (exactly so when N is whole)."""
    from gpfem_fenicsx.particles.adapt import graded_piece_count, graded_split

    h_a, h_b, N = 0.001, 0.016, 4  # ratio 2 per piece
    L = N * (h_b - h_a) / np.log(h_b / h_a)
    assert graded_piece_count(L, h_a, h_b) == pytest.approx(N, rel=1e-12)
    assert graded_piece_count(0.01, 0.002, 0.002) == pytest.approx(5.0)
    w = graded_split(N, h_a, h_b)
    sizes = np.diff(np.concatenate([[0.0], w, [1.0]])) * L
    assert sizes.sum() == pytest.approx(L)
    np.testing.assert_allclose(sizes[1:] / sizes[:-1], 2.0, rtol=1e-12)
    # a piece spans h from h(s_k) to h(s_k+1): its size is their mean over ln(ratio)
    np.testing.assert_allclose(sizes, h_a * 2.0 ** np.arange(N) / np.log(2.0), rtol=1e-12)
    np.testing.assert_allclose(graded_split(4, 0.3, 0.3), [0.25, 0.5, 0.75])


def test_a_long_surface_edge_between_fine_and_coarse_targets_is_split_graded():
    """The sampler's 20 degree shoe run stopped on a fan of twelve 2.5-degree slivers: a
    21 mm surface edge from a refined particle (target 0.94 mm) to a coarse one (13 mm) was
    split uniformly at the smaller target above a coarse interior.  Graded, the edge of a
    unit square's top from h = 0.02 to h = 0.3 gets round(ln 15 / 0.28) = 10 particles
    closer together at the fine end (the square flattened to 1/10 in height, so that the
    cell under the edge allows them: ``interior_piece_limit``)."""
    from gpfem_fenicsx.particles.adapt import adapt

    pts, cells = structured(1, 1)  # corners 0 (0,0), 1 (1,0), 2 (0,1), 3 (1,1)
    pts[[0, 1], 1] = 0.9
    target = np.array([0.3, 0.3, 0.02, 0.3])
    boundary = boundary_edges(cells)
    settings = adapt_settings(min_size=0.02, remove_fraction=0.0, boundary_clearance=0.0)
    plan = adapt(pts, cells, boundary, np.ones(boundary.shape[0], np.int32), target,
                 np.zeros(cells.shape[0]), np.zeros(4, bool), settings)  # fmt: skip
    top = plan.new_points[np.isclose(plan.new_points[:, 1], 1.0)]
    assert top.shape[0] == round(np.log(15.0) / 0.28) - 1
    x = np.sort(top[:, 0])
    gaps = np.diff(np.concatenate([[0.0], x, [1.0]]))
    assert np.all(np.diff(gaps) > 0)  # growing from the fine corner (0, 1)
    assert gaps[0] == pytest.approx(0.02, rel=0.5)


def test_a_boundary_edge_is_split_no_finer_than_the_cell_under_it():
    """The 20 degree shoe stopped on a fan of 4-degree slivers: a heaving surface edge of
    15 mm, its ends yielding (target 0.94 mm), over an interior particle 10 mm deep, was
    split into 15 pieces.  The split is capped at max(1, floor(2 L / d)): a unit square's top
    edge over its corner (d = L) gets 2 pieces, not the 50 of its targets, a flat cell
    (d = L / 8) allows 16 and a tall one (d = 3 L) none; the re-triangulated square has no
    angle below 25 degrees."""
    from gpfem_fenicsx.particles.adapt import adapt, interior_piece_limit

    pts, cells = structured(1, 1)
    boundary = boundary_edges(cells)
    top = np.flatnonzero(np.all(np.isclose(pts[boundary, 1], 1.0), axis=1))
    np.testing.assert_array_equal(interior_piece_limit(pts, cells, boundary)[top], [2])
    flat = pts.copy()
    flat[[0, 1], 1] = 1.0 - 1.0 / 8.0
    np.testing.assert_array_equal(interior_piece_limit(flat, cells, boundary)[top], [16])
    tall = pts * [1.0, 3.0]
    top_tall = np.flatnonzero(np.all(np.isclose(tall[boundary, 1], 3.0), axis=1))
    np.testing.assert_array_equal(interior_piece_limit(tall, cells, boundary)[top_tall], [1])
    settings = adapt_settings(min_size=0.02, remove_fraction=0.0, boundary_clearance=0.0)
    plan = adapt(pts, cells, boundary, np.ones(boundary.shape[0], np.int32), np.full(4, 0.02),
                 np.zeros(cells.shape[0]), np.zeros(4, bool), settings)  # fmt: skip
    on_top = np.isclose(plan.new_points[:, 1], 1.0)
    assert on_top.sum() == 1 and plan.new_points[on_top, 0] == pytest.approx([0.5])
    new_pts = np.vstack([pts, plan.new_points])
    new_cells = constrained_triangulation(new_pts, plan.boundary)
    assert signed_areas(new_pts, new_cells).sum() == pytest.approx(1.0)
    assert cell_angles(new_pts, new_cells).min() > 25.0


def test_two_particles_squeezed_together_round_a_tip_are_merged():
    """Soil flowing round the piston sampler's tip pushed two contact particles to 0.05 mm
    apart (spacing 0.94 mm): a 0.7 degree needle no remesh repaired, because the contour
    turns there by more than ``boundary_angle``.  On a half disc whose arc has particles
    every 15 degrees (turn 15 degrees) and one extra particle 1 degree from another, all in
    contact, one of the pair is merged and no other particle."""
    from gpfem_fenicsx.particles.adapt import adapt

    theta = np.radians(np.concatenate([np.arange(0.0, 181.0, 15.0), [46.0]]))
    theta.sort()
    pts = np.column_stack([np.cos(theta), np.sin(theta)])
    n = pts.shape[0]
    boundary = np.stack([np.arange(n), (np.arange(n) + 1) % n], 1)
    cells = constrained_triangulation(pts, boundary)
    pair = np.flatnonzero(np.isclose(np.degrees(theta), 45.0) | np.isclose(np.degrees(theta), 46.0))
    settings = adapt_settings(min_size=0.0, boundary_clearance=0.0)
    plan = adapt(pts, cells, boundary, np.ones(n, np.int32), np.full(n, 0.26),
                 np.zeros(cells.shape[0]), np.ones(n, bool), settings)  # fmt: skip
    assert plan.removed_boundary == 1
    assert np.flatnonzero(~plan.keep)[0] in pair


def test_interior_particle_next_to_a_long_surface_edge_is_dropped():
    """The piston sampler stopped on a 3 degree cell: an interior particle 0.5 mm below a
    9 mm surface edge, the sliver's obtuse angle (122 degrees) at a boundary particle where
    the contour turns (no merge), so no rule applied.  Here the edge (1, 0.6) - (0.3, 0.6)
    has a particle 0.03 below its end (distance 0.04 L < clearance 0.3 L): it is dropped and
    the smallest angle rises above 10 degrees; 0.4 below (no sliver) it stays.  The contour
    turns up by 80 degrees at (0.3, 0.6), so that particle is no merge candidate."""

    ring = np.array([[0, 0], [1, 0], [1, 0.6], [0.3, 0.6], [0.25, 0.9], [0, 0.9]], dtype=float)
    boundary = np.stack([np.arange(6), (np.arange(6) + 1) % 6], 1)
    for depth, dropped in ((0.03, True), (0.4, False)):
        pts = np.vstack([ring, [[0.28, 0.6 - depth]]])
        cavity = constrained_triangulation(pts, boundary)
        out = _remove_slivers(pts, np.zeros(0, dtype=np.int64), np.zeros((0, 3), np.int64),
                              cavity, boundary, [pts[:, :1]], sliver_angle=10.0,
                              clearance=0.3)  # fmt: skip
        new_pts, cavity = out[0], out[3]
        assert (new_pts.shape[0] == 6) == dropped
        assert abs(signed_areas(new_pts, cavity).sum() - polygon_area(pts, boundary)) < 1e-14
        if dropped:
            assert cell_angles(new_pts, cavity).min() > 10.0


def test_a_remesh_that_makes_a_flatter_cell_than_the_old_mesh_is_refused(monkeypatch):
    """The safety net: with the sliver cleanup switched off, a particle the plan puts 1e-3
    above a boundary edge makes a 0.1 degree cell; the remesh raises WorseMeshError (the
    simulation keeps the old mesh) instead of returning it."""
    from scipy.sparse import csr_matrix

    import gpfem_fenicsx.particles.manager as manager_module
    from gpfem_fenicsx.particles.adapt import adapt as real_adapt
    from gpfem_fenicsx.particles.manager import WorseMeshError

    pts, cells = structured(4, 4)
    cloud = cloud_of(pts, cells)

    def adapt_with_a_particle_on_the_base(*args, **kwargs):
        plan = real_adapt(*args, **kwargs)
        plan.new_points = np.array([[0.375, 1e-3]])
        plan.interpolation = csr_matrix(([1.0], ([0], [0])), shape=(1, pts.shape[0]))
        plan.touched[:] = True
        return plan

    def no_cleanup(cavity, *args, **kwargs):
        return cavity

    monkeypatch.setattr(manager_module, "adapt", adapt_with_a_particle_on_the_base)
    monkeypatch.setattr(manager_module, "clean_slivers", no_cleanup)
    settings = remesh_settings(remove_fraction=0.0, boundary_clearance=0.0)
    with pytest.raises(WorseMeshError, match="degree cell at"):
        ParticleManager(settings).remesh(cloud, CENTROID, np.zeros(cells.shape[0]),
                                         np.zeros(pts.shape[0], bool))  # fmt: skip


def test_needle_at_the_surface_loses_its_interior_end():
    """A needle (95-76-9 degrees): a surface particle v, an interior particle w 0.04 from it
    and a far third particle, as where a refined heave patch meets a coarse particle (the
    piston sampler's surface).  Its obtuse vertex v is on the boundary, so the sliver rule
    cannot drop it: the cleanup drops w, and only w, and keeps the area and the boundary."""
    from gpfem_fenicsx.particles.slivers import _needle_ends

    pts = np.array([[0, 0], [1, 0], [1, 1], [0.5, 1], [0.45, 1], [0, 1],  # 3 = v
                    [0.46, 0.985], [0.62, 0.75], [0.4, 0.93], [0.2, 1]])  # 6 = w  # fmt: skip
    boundary = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [4, 9], [9, 5], [5, 0]])
    cavity = np.array([[3, 7, 2], [3, 6, 7], [4, 6, 3], [6, 8, 7], [6, 4, 8], [1, 2, 7],
                       [0, 1, 7], [0, 7, 8], [9, 8, 4], [0, 8, 9], [0, 9, 5]])  # fmt: skip
    angles = cell_angles(pts, cavity)
    np.testing.assert_allclose(np.sort(angles[1]), [8.6, 76.3, 95.1], atol=0.1)
    on_boundary = np.zeros(10, dtype=bool)
    on_boundary[boundary.ravel()] = True
    # a sliver (one particle near the segment of two others) is not a needle
    sliver = np.array([[0, 1, 2]])
    flat = np.array([[170.0, 5.0, 5.0]])
    assert _needle_ends(sliver, flat, np.zeros(10, dtype=bool)).size == 0
    np.testing.assert_array_equal(_needle_ends(cavity[1:2], angles[1:2], on_boundary), [6])
    empty = np.zeros((0, 3), dtype=np.int64)
    values = pts[:, 0] + 2 * pts[:, 1]
    new_pts, _, kept, cavity, new_boundary, nodal, removed, _ = _remove_slivers(
        pts, np.zeros(0, dtype=np.int64), empty, cavity, boundary,
        [values[:, None]], sliver_angle=10.0,
    )  # fmt: skip
    cells = np.vstack([kept, cavity])
    assert removed == 1
    np.testing.assert_array_equal(new_pts, np.delete(pts, 6, axis=0))
    np.testing.assert_array_equal(nodal[0][:, 0], np.delete(values, 6))
    assert cell_angles(new_pts, cells).min() > 11.0
    assert abs(signed_areas(new_pts, cells).sum() - 1.0) < 1e-14
    np.testing.assert_array_equal(new_pts[new_boundary], pts[boundary])


def test_needles_at_a_refinement_front_are_cleaned_to_the_end():
    """The piston sampler's remesh at 0.23 s of advance (a 12 mm patch cut from it, kept
    and cavity cells as the remesher had them): t/8 particles inserted next to 16 mm ones
    leave needles, and each drop can leave another.  The sweeps go on until none is flatter
    than 10 degrees (eight sweeps left a 3.4 degree cell and the remesh was refused); the
    patch's area and contour are kept."""
    from pathlib import Path


    patch = np.load(Path(__file__).parent / "data" / "refinement_front_needles.npz")
    pts, kept, cavity, boundary = (patch[k] for k in ("points", "kept", "cavity", "boundary"))
    area = signed_areas(pts, np.vstack([kept, cavity])).sum()
    assert cell_angles(pts, cavity).min() < 10.0
    short = _remove_slivers(pts, np.arange(kept.shape[0]), kept, cavity, boundary,
                            [pts[:, :1]], sliver_angle=10.0, passes=8)  # fmt: skip
    assert cell_angles(short[0], np.vstack([short[2], short[3]])).min() < 5.0
    new_pts, _, kept, cavity, new_boundary, _, removed, _ = _remove_slivers(
        pts, np.arange(kept.shape[0]), kept, cavity, boundary, [pts[:, :1]],
        sliver_angle=10.0,
    )  # fmt: skip
    cells = np.vstack([kept, cavity])
    assert cell_angles(new_pts, cells).min() >= 10.0
    assert 0 < removed < 0.25 * pts.shape[0]
    assert abs(signed_areas(new_pts, cells).sum() - area) < 1e-12 * area
    np.testing.assert_array_equal(new_pts[new_boundary], pts[boundary])


def test_needle_fan_under_a_finely_split_surface_merges_a_surface_particle():
    """The piston sampler's remesh at 0.30 s of advance (a 50 mm patch of the heave outside
    the tube; each contour edge cut from the mesh has its own negative tag): a particle 10 mm
    under the free surface is fanned to surface edges of 0.6-2.3 mm, and a 2.9 degree needle
    was left that no drop removes (the remesh was refused: under half the 10 degree sliver
    angle).  A surface particle where the contour is straight (turn 0.01 degree) is merged
    instead: no cell is refused (9.6 degrees here), the area is kept to 1e-6."""
    from pathlib import Path


    patch = np.load(Path(__file__).parent / "data" / "heave_needle_fan.npz")
    pts, kept, cavity, boundary, tags = (patch[k] for k in ("points", "kept", "cavity",
                                                            "boundary", "tags"))  # fmt: skip
    area = signed_areas(pts, np.vstack([kept, cavity])).sum()
    surface = tags[tags >= 0][0]
    new_pts, _, kept, cavity, _, _, removed, new_tags = _remove_slivers(
        pts, np.arange(kept.shape[0]), kept, cavity, boundary, [pts[:, :1]],
        sliver_angle=10.0, tags=tags,
    )  # fmt: skip
    cells = np.vstack([kept, cavity])
    assert cell_angles(new_pts, cells).min() > 9.0
    assert abs(signed_areas(new_pts, cells).sum() - area) < 1e-6 * area
    assert np.count_nonzero(new_tags == surface) < np.count_nonzero(tags == surface)
    np.testing.assert_array_equal(np.sort(new_tags[new_tags < 0]), np.sort(tags[tags < 0]))
    assert 0 < removed <= 4


def test_clearance_from_a_stretched_contour_is_measured_against_the_target():
    """The cavity's bore stretches its boundary edges to twice their length while the ring of
    particles under it thins: an interior particle 0.4 h_t under an edge of 2 h_t (h_t its
    target) is a sound cell, and removing it (as a clearance of 0.3 times the edge's length
    did) added 2 % to the cavity pressure error in five remeshes.  It stays; a particle
    0.1 h_t under the same edge crowds the contour and goes."""
    from gpfem_fenicsx.particles.adapt import adapt

    settings = adapt_settings(min_size=0.0, remove_fraction=0.0, boundary_clearance=0.3)
    for depth, kept in ((0.4, True), (0.1, False)):
        # a unit-target strip: boundary edge (0, 0)-(2, 0) over the interior particle 4
        pts = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0], [1.0, depth]])
        cells = orient_counter_clockwise(pts, np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4],
                                                        [3, 0, 4]]))  # fmt: skip
        boundary = boundary_edges(cells)
        plan = adapt(pts, cells, boundary, np.ones(boundary.shape[0], np.int32),
                     np.ones(5), np.zeros(4), np.zeros(5, bool), settings)  # fmt: skip
        assert bool(plan.keep[4]) is kept, depth


def test_a_boundary_edge_split_on_its_chord_fans_its_cell_and_keeps_its_state():
    """With ``fan_splits``, a remesh whose only change is a split of boundary edges at points
    on their chords replaces each split edge's cell by the fan from its opposite vertex:
    every other cell is kept as it was, and the children carry their parent's Gauss-point
    values exactly (the P1 field is unchanged, so the split keeps the discrete equilibrium;
    re-triangulating the cells around the split maps their state: 5 % of a cavity's bore
    pressure)."""
    pts, cells = structured(4, 4)
    value = np.arange(cells.shape[0], dtype=float).reshape(-1, 1, 1)
    cloud = cloud_of(pts, cells, initial_size=0.25, state=value)
    top_middle = int(np.flatnonzero(np.isclose(pts[:, 0], 0.5) & np.isclose(pts[:, 1], 1.0))[0])
    sizes = cloud.state.initial_size.copy()
    sizes[top_middle] = 0.05  # the two top edges at it are split
    cloud.state = replace(cloud.state, initial_size=sizes)
    # the children of these right-angled cells have angles below the default quality_angle
    # (20 degrees), under which a remesh rebuilds a cell and so refuses the fan
    settings = remesh_settings(remove_fraction=0.0, boundary_clearance=0.0, quality_angle=10.0,
                               fan_splits=True)  # fmt: skip
    new, report = ParticleManager(settings).remesh(
        cloud, CENTROID, np.zeros(cells.shape[0]), np.zeros(pts.shape[0], bool)
    )
    assert report.inserted == 2 and new.num_points == pts.shape[0] + 2
    assert report.remeshed_cells == 2 and new.cells.shape[0] == cells.shape[0] + 2
    np.testing.assert_array_equal(new.points[: pts.shape[0]], pts)
    old = {tuple(sorted(c)): v for c, v in zip(cells.tolist(), value[:, 0, 0])}
    carried = new.state.material[0].values[:, 0, 0]
    split = [c for c in old if not any(set(c) <= set(k) for k in new.cells.tolist())]
    assert len(split) == 2
    for cell, v in zip(new.cells.tolist(), carried):
        if tuple(sorted(cell)) in old:  # a kept cell keeps its own value
            assert v == old[tuple(sorted(cell))]
        else:  # a child: its old vertices in one split parent, with the parent's value
            own = {k for k in cell if k < pts.shape[0]}
            parents = [c for c in split if own <= set(c)]
            assert len(parents) == 1 and v == old[parents[0]]
    assert signed_areas(new.points, new.cells).min() > 0
    assert abs(report.area_change) < 1e-14
