"""The adaptation passes one by one, on arrays (``particles.adapt``)."""

from __future__ import annotations

import numpy as np

from gpfem_fenicsx.particles.adapt import (
    _Work,
    contact_targets,
    insert_in_yielded_cells,
    merge_boundary,
    remove_crowded,
    remove_deep_interior,
    remove_near_boundary,
    remove_sliver_vertices,
    split_boundary,
)
from gpfem_fenicsx.particles.geometry import boundary_edges, orient_counter_clockwise
from tests.particles.test_remesh_arrays import adapt_settings, structured


def work_on(pts, cells, target=0.25, in_contact=None, **keys) -> _Work:
    """A pass's working state on a triangulation (one boundary tag), the target uniform."""
    boundary = boundary_edges(cells)
    n = pts.shape[0]
    contact = np.zeros(n, bool) if in_contact is None else in_contact
    return _Work(pts, cells, boundary, np.ones(boundary.shape[0], np.int32),
                 np.full(n, float(target)), contact, adapt_settings(**keys))  # fmt: skip


def interior(pts, width=1.0, height=1.0):
    return (pts[:, 0] > 0) & (pts[:, 0] < width) & (pts[:, 1] > 0) & (pts[:, 1] < height)


def test_contact_targets_only_where_a_particle_touches_and_refine_contact_is_on():
    pts, cells = structured(4, 4)
    touching = np.zeros(pts.shape[0], bool)
    touching[[20, 21]] = True
    work = work_on(pts, cells, in_contact=touching, contact_size=0.05)
    contact_targets(work)
    assert np.all(work.target[touching] == 0.05) and np.all(work.target[~touching] == 0.25)
    work = work_on(pts, cells, in_contact=touching, contact_size=0.05, refine_contact=False)
    contact_targets(work)
    assert np.all(work.target == 0.25)


def test_remove_crowded_takes_interior_particles_closest_first_never_two_neighbours():
    """Targets 4 times the spacing (remove_fraction 0.5: edges under 0.5 h_t crowd): every
    edge crowds, so the pass removes interior particles, none on the boundary and no two
    joined by an edge."""
    pts, cells = structured(8, 8)
    work = work_on(pts, cells, target=0.5)
    remove_crowded(work)
    removed = np.flatnonzero(work.removed)
    assert removed.size > 0 and np.all(interior(pts)[removed])
    edges = np.vstack([cells[:, [0, 1]], cells[:, [1, 2]], cells[:, [2, 0]]])
    assert not np.any(work.removed[edges[:, 0]] & work.removed[edges[:, 1]])
    work = work_on(pts, cells, target=0.2)  # every edge at least 0.625 h_t: none crowds
    remove_crowded(work)
    assert not work.removed.any()


def test_remove_near_boundary_by_the_clearance_of_the_contour_spacing():
    """A particle 0.02 under the middle of the top edge of a four-cell square (edge 1, target
    0.25: the spacing is the target) goes at clearance 0.3 (0.075) and stays at 0.05."""
    ring = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    for clearance, goes in ((0.3, True), (0.05, False)):
        pts = np.vstack([ring, [[0.5, 0.98]]])
        cells = orient_counter_clockwise(pts, np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4],
                                                        [3, 0, 4]]))  # fmt: skip
        work = work_on(pts, cells, boundary_clearance=clearance)
        remove_near_boundary(work)
        assert work.removed.tolist() == [False] * 4 + [goes]


def test_remove_sliver_vertices_drops_interior_obtuse_vertices_and_flags_boundary_ones():
    """A particle 1e-3 above the bottom edge's midpoint makes a sliver whose obtuse vertex is
    interior (it goes); the same particle on the edge (then a boundary particle) is only
    flagged for merging."""
    ring = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    pts = np.vstack([ring, [[0.5, 1e-3], [0.5, 0.5]]])
    cells = orient_counter_clockwise(pts, np.array([[0, 1, 4], [1, 5, 4], [0, 4, 5],
                                                    [1, 2, 5], [2, 3, 5], [3, 0, 5]]))  # fmt: skip
    work = work_on(pts, cells)
    flagged = remove_sliver_vertices(work)
    assert np.flatnonzero(work.removed).tolist() == [4] and not flagged.any()
    pts[4], pts[5] = [0.5, 0.0], [0.5, 0.02]  # 4 on the bottom side, 5 just above it
    cells = orient_counter_clockwise(pts, np.array([[0, 4, 5], [4, 1, 5], [1, 2, 5],
                                                    [2, 3, 5], [3, 0, 5]]))  # fmt: skip
    # (0, 4, 5) and (4, 1, 5) are 2.3-degree slivers with their 90-degree vertex at 4
    work = work_on(pts, cells)
    flagged = remove_sliver_vertices(work)
    assert not work.removed.any() and flagged[4]


def test_remove_deep_interior_leaves_boundary_particles_to_the_merge():
    pts, cells = structured(4, 4)
    deep = np.zeros(pts.shape[0], bool)
    deep[[6, 2]] = True  # 6 interior, 2 on the bottom side
    work = work_on(pts, cells)
    remove_deep_interior(work, deep)
    assert np.flatnonzero(work.removed).tolist() == [6]
    merge_boundary(work, np.zeros(pts.shape[0], bool), deep)
    assert work.removed[2] and work.removed_boundary == 1  # merged, whatever its crowding


def test_merge_boundary_on_straight_stretches_never_at_a_corner():
    """Targets 4 times the spacing: the crowded particles of the straight sides merge (no two
    neighbours in one pass), the four corners never; the contour stays closed."""
    pts, cells = structured(8, 8)
    work = work_on(pts, cells, target=0.5)
    merge_boundary(work, np.zeros(pts.shape[0], bool), np.zeros(pts.shape[0], bool))
    corners = [0, 8, 72, 80]
    assert work.removed_boundary > 0 and not work.removed[corners].any()
    boundary = work.boundary
    assert sorted(boundary[:, 0].tolist()) == sorted(boundary[:, 1].tolist())
    assert not np.any(work.removed[boundary])
    work = work_on(pts, cells, target=0.5, boundary_angle=0.0)  # no straight-side merges
    merge_boundary(work, np.zeros(pts.shape[0], bool), np.zeros(pts.shape[0], bool))
    assert work.removed_boundary == 0


def test_split_boundary_grades_a_long_edge_and_refuses_particles_inside_a_body():
    """The top side of a one-cell-deep strip (edges 1, targets 0.25, cells 1 deep: at most
    2 L / d = 2 pieces) is split in 2 pieces, the new particle at the middle interpolating its
    ends; a forbidden zone over the middle vetoes every split there."""
    pts = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [0, 1]], float)
    cells = orient_counter_clockwise(pts, np.array([[0, 1, 4], [0, 4, 5], [1, 2, 3],
                                                    [1, 3, 4]]))  # fmt: skip
    work = work_on(pts, cells)
    work.set_budget()
    split_boundary(work)
    assert work.inserted_boundary == 6  # every side of length 1 (6 of them) in 2 pieces
    new = np.array(work.new_points)
    assert any(np.allclose(p, [0.5, 1.0]) for p in new)
    work = work_on(pts, cells)
    work.set_budget()
    split_boundary(work, forbidden=lambda p: p[:, 1] > 0.5)
    assert work.inserted_boundary == 4  # the two top sides refused


def test_insert_in_yielded_cells_largest_indicator_first_within_the_budget():
    pts, cells = structured(4, 4)
    indicator = np.zeros(cells.shape[0])
    indicator[[3, 7, 9]] = [0.5, 2.0, 1.0]
    work = work_on(pts, cells, min_size=0.05, refine_threshold=0.1, max_nodes=27)
    work.set_budget()  # 25 particles: two more allowed
    touched = insert_in_yielded_cells(work, indicator)
    assert work.inserted_interior == 2 and np.flatnonzero(touched).tolist() == [7, 9]
    np.testing.assert_allclose(work.new_points[0], pts[cells[7]].mean(axis=0))
    work = work_on(pts, cells, min_size=0.2, refine_threshold=0.1)  # cells 0.25: under 1.5 h
    assert not insert_in_yielded_cells(work, indicator).any()
