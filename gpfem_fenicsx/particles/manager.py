"""The particle manager: when to remesh, and one remesh of the node cloud (arrays in and out).

A remesh (rank 0, on the gathered :class:`NodeCloud`): target sizes, h-adaptive removal and
insertion (``adapt``), constrained Delaunay triangulation of the particles inside the
previous boundary (``triangulate``), nodal values of new particles by linear interpolation,
Gauss-point history by the chosen mapping (``transfer``).  It never imports formulations or
materials: the driver says which cells yield (the plastic indicator), which particles touch a
rigid body and how each cell field is to be mapped.  Counters and timings follow Kratos
DelaunayMeshing's remesh process.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..timing import timed
from .adapt import AdaptSettings, adapt, target_sizes
from .bodies import Bodies, BodyRules, body_rules
from .cloud import NodeCloud
from .geometry import (
    cell_angles,
    mean_edge_length_at_nodes,
    minimum_angles,
    polygon_area,
    shape_quality,
    signed_areas,
)
from .transfer import transfer_cell_data, vertex_patches
from .triangulate import TriangulationError, cavity_triangulation


class RemeshError(RuntimeError):
    """A remesh could not produce a valid mesh; the old mesh is kept."""


class WorseMeshError(RemeshError):
    """A remesh made a cell flatter than half the sliver angle and than the old mesh's worst.

    The old mesh is kept (the simulation goes on with it and remeshes after the next step):
    a 3-degree cell the remesh itself made stopped the piston sampler at 0.27 D, with the
    old mesh at 10.7 degrees.
    """


@dataclass(frozen=True)
class RemeshSettings:
    """When and how to remesh (``case.remeshing``)."""

    every: int = 0  # remesh every N converged steps (0: never on a schedule)
    min_angle: float = 0.0  # degrees: remesh when the smallest cell angle falls below
    min_quality: float = 0.0  # remesh when the smallest 4 sqrt(3) A / sum(l^2) falls below
    mapping: str = "centroid"
    adapt: AdaptSettings = field(default_factory=AdaptSettings)
    #: re-triangulate only the changed and poorly shaped cells (and a layer around them)
    local: bool = True
    #: cells with a smaller angle (degrees) are rebuilt by every remesh
    quality_angle: float = 20.0
    #: load factor of one nominal step (``refinement_indicator``; 0: no scaling)
    nominal_step: float = 0.0


@dataclass
class RemeshReport:
    """What one remesh did."""

    reason: str
    nodes_before: int
    nodes_after: int
    cells_before: int
    cells_after: int
    min_angle_before: float
    min_angle_after: float
    min_quality_after: float
    remeshed_cells: int  # old cells re-triangulated (local remeshing)
    removed: int
    inserted: int
    outside_points: int
    area_change: float  # relative
    seconds: float
    #: (corrected, uncorrectable) Gauss points brought back to the yield surface
    corrections: tuple = (0, 0)

    def line(self) -> str:
        """One log line."""
        return (
            f"remesh ({self.reason}): {self.nodes_before} -> {self.nodes_after} nodes, "
            f"{self.cells_before} -> {self.cells_after} cells ({self.remeshed_cells} rebuilt), "
            f"-{self.removed} +{self.inserted} nodes, "
            f"min angle {self.min_angle_before:.1f} -> {self.min_angle_after:.1f} deg, "
            f"{self.seconds * 1e3:.0f} ms"
        )


def initial_sizes(cloud: NodeCloud) -> np.ndarray:
    """Mean edge length at each particle of the initial mesh (its coarsening target)."""
    return mean_edge_length_at_nodes(cloud.points, cloud.cells)


class ParticleManager:
    """Decide when to remesh and rebuild the cloud's triangulation."""

    def __init__(self, settings: RemeshSettings):
        self.settings = settings
        self.count = 0
        self.last_step = 0
        #: load factor of the last remesh (the plastic indicator's baseline; 0 at the start)
        self.last_load_factor = 0.0
        self.angle_after_last = 60.0
        self.quality_after_last = 1.0
        self.seconds = 0.0

    def refinement_indicator(self, increment: np.ndarray, load_factor: float) -> np.ndarray:
        """The plastic increment since the last remesh over the nominal remeshing interval.

        increment * T / (t - t_last), with T = ``every`` nominal steps (one where only the
        distortion triggers) and t - t_last the load since the last remesh: a remesh that
        comes early (a distortion trigger, or ``every`` steps of which some were cut) sees
        the plastic zone the regular interval would, instead of a fraction of it coarsened
        back to the elastic size.
        """
        s = self.settings
        interval = load_factor - self.last_load_factor
        if s.nominal_step <= 0.0 or interval <= 0.0:
            return np.asarray(increment)
        return np.asarray(increment) * (max(s.every, 1) * s.nominal_step / interval)

    def due(self, step: int, min_angle: float, min_quality: float = 1.0) -> str | None:
        """The reason to remesh after converged step ``step``, or None.

        The distortion trigger compares with the quality the last remesh reached, so a mesh
        that a remesh cannot improve is not remeshed every step.
        """
        s = self.settings
        if s.every and step - self.last_step >= s.every:
            return "every"
        if s.min_angle and min_angle < s.min_angle and min_angle < 0.9 * self.angle_after_last:
            return "distortion"
        if (s.min_quality and min_quality < s.min_quality
                and min_quality < 0.9 * self.quality_after_last):  # fmt: skip
            return "quality"
        return None

    def record(self, report: RemeshReport | None, step: int, load_factor: float) -> None:
        """Count a remesh after converged step ``step`` (every rank, the same report).

        A failed remesh (``report`` None) only restarts the schedule, so the run goes on
        with its mesh for ``every`` steps.
        """
        self.last_step = step
        if report is None:
            return
        self.count += 1
        self.last_load_factor = load_factor
        self.angle_after_last = report.min_angle_after
        self.quality_after_last = report.min_quality_after
        self.seconds += report.seconds

    @timed("particle_manager")
    def remesh(self, cloud: NodeCloud, reference_points: np.ndarray, indicator: np.ndarray,
               in_contact: np.ndarray, reason: str = "", step: int = 0,
               bodies: Bodies | None = None) -> tuple[NodeCloud, RemeshReport]:  # fmt: skip
        """One remesh of ``cloud`` (rank 0).

        Args:
            cloud: the gathered cloud; its state must hold the particles' ``initial_size``.
            reference_points: (q, 2) Gauss points of the reference triangle.
            indicator: (m,) plastic indicator per cell.
            in_contact: (n,) bool per particle.
            reason: for the report.
            step: the converged step after which it happens (schedule counter).
            bodies: the rigid bodies (``bodies.Bodies``), or None.

        Returns the new cloud, whose state carries every nodal and Gauss-point field of the
        old one (``state`` module: the transfer rules) but no remesh inputs (contact flags,
        indicator) and no plastic baseline (the new epoch's measure is its baseline), and the
        report; the manager's counters change only through :meth:`record`.

        Raises:
            RemeshError: the boundary folded or the triangulation lost area.
        """
        in_contact = np.asarray(in_contact, dtype=bool)
        settings = self.settings.adapt
        rules = body_rules(bodies, cloud.points, cloud.boundary, in_contact,
                           settings.contact_size or settings.min_size,
                           settings.wrap_bodies)  # fmt: skip
        try:
            return self._remesh(cloud, reference_points, indicator, in_contact, reason, step,
                                rules)  # fmt: skip
        except WorseMeshError:
            raise
        except RemeshError:
            if not rules.wraps:
                raise
            # particles projected onto a body's face can sit on a boundary edge lying along
            # that face, which the constrained triangulation then cannot recover: retry
            # without splitting the edges that cross a body
            return self._remesh(cloud, reference_points, indicator, in_contact,
                                reason + ", unwrapped", step, rules.unwrapped())  # fmt: skip

    def _remesh(self, cloud, reference_points, indicator, in_contact, reason, step,
                rules: BodyRules) -> tuple[NodeCloud, RemeshReport]:  # fmt: skip
        tic = time.perf_counter()
        s = self.settings
        points, cells = cloud.points, cloud.cells
        n = points.shape[0]
        carried = replace(cloud.state, in_contact=None, refinement_indicator=None,
                          plastic_baseline=None, imbalance=())  # fmt: skip
        target = target_sizes(cells, n, indicator > s.adapt.refine_threshold,
                              carried.initial_size, s.adapt.min_size)  # fmt: skip
        plan = adapt(points, cells, cloud.boundary, cloud.boundary_tags, target, indicator,
                     in_contact, s.adapt, rules.forbidden, rules.project, rules.deep,
                     rules.wrap)  # fmt: skip
        quality = minimum_angles(points, cells)
        for attempt in range(4):
            kept_nodes = np.flatnonzero(plan.keep)
            renumber = np.full(n + plan.new_points.shape[0], -1, dtype=np.int64)
            renumber[kept_nodes] = np.arange(kept_nodes.size)
            renumber[n:] = kept_nodes.size + np.arange(plan.new_points.shape[0])
            new_points = np.vstack([points[kept_nodes], plan.new_points])
            boundary = renumber[plan.boundary]
            if np.any(boundary < 0):
                raise RemeshError("a boundary edge lost a particle")
            # local remeshing: the cells the plan changes, the poorly shaped ones and one layer
            # of neighbours are re-triangulated; every other cell (and its history) is kept
            touched = plan.touched | (quality < s.quality_angle)
            if s.local:
                patches = vertex_patches(cells, n)
                touched = (patches @ touched.astype(float)) > 0
            else:
                touched[:] = True
            kept_cells = np.flatnonzero(~touched)
            kept = renumber[cells[kept_cells]]
            try:
                cavity = cavity_triangulation(new_points, kept, boundary)
                break
            except TriangulationError as err:
                blocker = _edge_blocker(new_points, boundary, err)
                if blocker is None or attempt == 3:
                    raise RemeshError(str(err)) from None
                # an interior particle (almost) on a boundary edge: drop it and retry
                _drop_from_plan(plan, cells, n, kept_nodes, blocker)
        # nodal rows of the new points: kept particles, then the plan's interpolated ones
        shapes = [values.shape[1:] for values in carried.node_arrays()]
        nodal = [np.vstack([flat[kept_nodes], plan.interpolation @ flat])
                 for flat in (values.reshape(n, -1) for values in carried.node_arrays())]
        new_points, kept_cells, kept, cavity, boundary, nodal, cleaned, boundary_tags = (
            _remove_slivers(new_points, kept_cells, kept, cavity, boundary, nodal,
                            s.adapt.sliver_angle, plan.boundary_tags,
                            clearance=s.adapt.boundary_clearance)
        )  # fmt: skip
        rows = iter([values.reshape((-1, *shape)) for values, shape in zip(nodal, shapes)])
        carried = carried.map_nodes(lambda _: next(rows))
        new_cells = np.vstack([kept, cavity]).astype(np.int64)
        old_area = float(np.sum(signed_areas(points, cells)))
        new_area = float(np.sum(signed_areas(new_points, new_cells)))
        enclosed = polygon_area(new_points, boundary)
        if abs(new_area - enclosed) > 1e-9 * abs(enclosed) or np.any(
            signed_areas(new_points, new_cells) <= 0
        ):
            raise RemeshError(f"triangulated area {new_area:.6g} != enclosed {enclosed:.6g}")
        used = np.zeros(new_points.shape[0], dtype=bool)
        used[new_cells.ravel()] = True
        if not used.all():  # a particle in no cell would break the mesh distribution
            raise RemeshError(f"{int((~used).sum())} particle(s) in no cell, e.g. at "
                              f"{new_points[np.flatnonzero(~used)[0]]}")  # fmt: skip
        if np.any(np.sort(new_cells, axis=1)[:, 1:] == np.sort(new_cells, axis=1)[:, :-1]):
            raise RemeshError("a cell repeats a particle")
        angles_after = minimum_angles(new_points, new_cells)
        worst = int(np.argmin(angles_after))
        if angles_after[worst] < min(0.5 * s.adapt.sliver_angle, float(quality.min())):
            where = new_points[new_cells[worst]].mean(axis=0)
            raise WorseMeshError(f"it made a {angles_after[worst]:.2g} degree cell at "
                                 f"({where[0]:.4g}, {where[1]:.4g}), the old mesh's smallest "
                                 f"angle is {quality.min():.3g}")  # fmt: skip
        gauss = carried.material + carried.kinematic
        mapped, outside = transfer_cell_data(
            points, cells, new_points, cavity, reference_points,
            {k: f.values for k, f in enumerate(gauss)}, {k: f.kind for k, f in enumerate(gauss)},
            s.mapping,
        )  # fmt: skip
        gauss = [replace(f, values=np.concatenate([f.values[kept_cells], mapped[k]]))
                 for k, f in enumerate(gauss)]  # fmt: skip
        split = len(carried.material)
        carried = replace(carried, material=tuple(gauss[:split]), kinematic=tuple(gauss[split:]))
        new = NodeCloud(new_points, new_cells, boundary, boundary_tags, carried)
        seconds = time.perf_counter() - tic
        report = RemeshReport(
            reason=reason,
            nodes_before=n,
            nodes_after=new.num_points,
            cells_before=cells.shape[0],
            cells_after=new_cells.shape[0],
            remeshed_cells=int(touched.sum()),
            min_angle_before=float(quality.min()),
            min_angle_after=float(angles_after.min()),
            min_quality_after=float(shape_quality(new_points, new_cells).min()),
            removed=plan.removed_interior + plan.removed_boundary + cleaned,
            inserted=plan.inserted_interior + plan.inserted_boundary,
            outside_points=outside,
            area_change=(new_area - old_area) / old_area,
            seconds=seconds,
        )
        return new, report


def _edge_blocker(points: np.ndarray, boundary: np.ndarray, err) -> int | None:
    """The interior particle nearest to the boundary edge a triangulation could not recover.

    None if the error names no edge or the nearest particle is on the boundary (the boundary
    itself folds) or farther than a quarter of the edge length.
    """
    edge = getattr(err, "edge", None)
    if edge is None:
        return None
    a, b = points[edge[0]], points[edge[1]]
    ab = b - a
    length2 = float(ab @ ab)
    s = np.clip(((points - a) @ ab) / max(length2, 1e-300), 0.0, 1.0)
    distance = np.hypot(*(points - (a + s[:, None] * ab)).T)
    distance[list(edge)] = np.inf
    k = int(np.argmin(distance))
    if distance[k] > 0.25 * np.sqrt(length2) or np.isin(k, boundary):
        return None
    return k


def _drop_from_plan(plan, cells: np.ndarray, n: int, kept_nodes: np.ndarray, k: int) -> None:
    """Remove particle ``k`` (numbered as in the new points) from an adaptation plan."""
    if k < kept_nodes.size:
        old = kept_nodes[k]
        plan.keep[old] = False
        plan.touched[np.any(cells == old, axis=1)] = True
        plan.removed_interior += 1
        return
    j = k - kept_nodes.size
    rows = np.setdiff1d(np.arange(plan.new_points.shape[0]), [j])
    plan.new_points = plan.new_points[rows]
    plan.interpolation = plan.interpolation[rows]
    plan.boundary = np.where(plan.boundary > n + j, plan.boundary - 1, plan.boundary)
    plan.inserted_interior -= 1


def _kept_across(kept: np.ndarray, flat_cells: np.ndarray, obtuse: np.ndarray) -> np.ndarray:
    """Mask of the kept cells sharing the edge opposite each flat cell's obtuse vertex."""
    local = np.arange(3)
    edges = np.array([np.sort(cell[local != k]) for cell, k in zip(flat_cells, obtuse)])
    release = np.zeros(kept.shape[0], dtype=bool)
    for a, b in edges:
        release |= np.any(kept == a, axis=1) & np.any(kept == b, axis=1)
    return release


def _flip_ears(points: np.ndarray, cavity: np.ndarray, ears: np.ndarray,
               corners: np.ndarray) -> np.ndarray | None:  # fmt: skip
    """Flip the long edge of each flat ear (v on segment a-b) with the cavity cell across it.

    The ear (v, a, b) and its neighbour (p, q, w) (p-q = a-b, counter-clockwise) become
    (p, v, w) and (v, q, w): the neighbour split at v, which lies on its edge; the ear itself
    may be inverted by round-off.  A flip is made only when both new cells are positive and it
    raises the smallest angle of the pair.  None when nothing was flipped.
    """
    cavity = cavity.copy()
    done = False
    for ear, corner in zip(ears, corners):
        if ear < 0:
            continue  # a kept cell: not ours to flip
        v = cavity[ear, corner]
        a, b = cavity[ear, (corner + 1) % 3], cavity[ear, (corner + 2) % 3]
        across = np.flatnonzero(np.any(cavity == a, axis=1) & np.any(cavity == b, axis=1))
        across = across[across != ear]
        if across.size != 1:
            continue
        # the neighbour, rotated to (p, q, w): positively oriented, so the pair's new cells
        # (p, v, w) and (v, q, w) are too when v lies across p-q (a flat ear may be inverted)
        cell = cavity[across[0]]
        k = int(np.flatnonzero((cell != a) & (cell != b))[0])
        p, q, w = cell[(k + 1) % 3], cell[(k + 2) % 3], cell[k]
        old = cavity[[ear, across[0]]]
        new = np.array([(p, v, w), (v, q, w)])
        if not (np.all(signed_areas(points, new) > 0)
                and cell_angles(points, new).min() > cell_angles(points, old).min()):  # fmt: skip
            continue
        cavity[ear], cavity[across[0]] = new
        done = True
    return cavity if done else None


def _remove_slivers(points, kept_cells, kept, cavity, boundary, nodal, sliver_angle,
                    tags=None, passes: int = 32, clearance: float = 0.3):  # fmt: skip
    """Clean the new cells flatter than ``sliver_angle`` (degrees).

    A constrained re-triangulation can leave a sliver where a particle sits almost on the
    segment between two others.  By the kind of its obtuse vertex v:
    1. v interior: v is dropped (its nodal values go with it; the others are unchanged) and
       the cells around it are re-triangulated; kept cells that touch it join the cavity
       (their history is then mapped).
    1b. v on the boundary and the cell a needle (its shortest edge, v to w, under half the
       next one: two particles close together and a far third, e.g. 103-73-4 degrees where
       a refined surface patch meets a coarse particle at the piston sampler's heave): w is
       dropped if it is interior.
    2. v on the boundary and the sliver an ear (both its edges at v are boundary edges with
       one tag: v was inserted on a straight stretch of the contour, and the triangulator
       closed the three collinear particles into a flat cell), or an ear at another vertex
       (a spike of the contour): that tip is dropped and its two boundary edges merged; the
       contour loses the ear's area (a sliver).
    2b. v on the boundary and the sliver's third vertex an interior particle closer than
       ``clearance`` times the sliver's boundary edge to it (a centroid inserted next to a
       long surface edge: a 3 degree cell at the piston sampler's heaving surface): that
       particle is dropped, as ``adapt`` drops old particles that close to the contour.
    2c. after the first sweep, when 1-2b find nothing: a needle flatter than half
       ``sliver_angle`` (which the remesher would refuse) whose shortest edge is a boundary
       edge (a far interior particle fanned to a finely split straight surface, the piston
       sampler's heave): v is merged if the contour turns there by under 5 degrees.
    3. otherwise (v on the boundary, the sliver against a kept cell or a poor cavity cell):
       the kept cells across the sliver's long edge join the cavity, or else that edge is
       flipped (``_flip_ears``), so that v connects inward.
    The sweeps repeat (up to ``passes``) until no cell is flatter than ``sliver_angle``:
    where a refined patch meets coarse particles each drop can leave a new needle (the piston
    sampler's refinement front needed 12 sweeps, and its remesh was refused after 8).
    Returns the updated (points, kept_cells, kept, cavity, boundary, nodal, removed count,
    tags).
    """
    tags = np.zeros(boundary.shape[0], dtype=np.int64) if tags is None else np.asarray(tags)
    removed_total = 0
    boundary, tags, doubled = _merge_coincident(points, boundary, tags)
    if doubled.size:  # particles pushed onto one spot (two onto a tool's corner)
        points, kept_cells, kept, cavity, boundary, nodal = _drop_particles(
            points, kept_cells, kept, boundary, nodal, doubled
        )
        removed_total += int(doubled.size)
    for sweep in range(passes):
        on_boundary = np.zeros(points.shape[0], dtype=bool)
        on_boundary[boundary.ravel()] = True
        cells = np.vstack([kept, cavity])
        angles = cell_angles(points, cells)
        flat = np.flatnonzero(angles.min(axis=1) < sliver_angle)
        if flat.size == 0:
            break
        obtuse = np.argmax(angles[flat], axis=1)
        vertices = cells[flat, obtuse]
        needle_ends = _needle_ends(cells[flat], angles[flat], on_boundary)
        drop = np.unique(np.concatenate([vertices[~on_boundary[vertices]], needle_ends]))
        if drop.size == 0 and clearance > 0:
            drop = _near_contour(points, cells[flat], boundary, on_boundary, clearance)
        if drop.size == 0:
            # straight-contour merges only in the first pass (each halves a fan's surface;
            # a wider turn than 5 deg, or the first boundary pass instead of the first
            # pass, took the tapered sampler less far), except at needles on a boundary edge
            needle = _needles_on_the_contour(cells[flat], angles[flat], on_boundary)
            needle &= angles[flat].min(axis=1) < 0.5 * sliver_angle  # those the check refuses
            chosen, straight = np.ones(flat.size, dtype=bool), 5.0 if sweep == 0 else 0.0
            if sweep > 0 and needle.any():
                chosen, straight = needle, 5.0
            boundary, tags, merged = _merge_ears(points, boundary, tags, cells[flat][chosen],
                                                 obtuse[chosen], straight)  # fmt: skip
            drop = merged
        if drop.size == 0:
            ears, corners = flat, obtuse
            release = _kept_across(kept, cells[ears], corners)
            if release.any():
                kept_cells, kept = kept_cells[~release], kept[~release]
                try:
                    cavity = cavity_triangulation(points, kept, boundary)
                except TriangulationError as err:
                    raise RemeshError(str(err)) from None
                continue
            flipped = _flip_ears(points, cavity, ears - kept.shape[0], corners)
            if flipped is None:
                break
            cavity = flipped
            continue
        points, kept_cells, kept, cavity, boundary, nodal = _drop_particles(
            points, kept_cells, kept, boundary, nodal, drop
        )
        removed_total += int(drop.size)
    return points, kept_cells, kept, cavity, boundary, nodal, removed_total, tags


def _needles(flat_cells, angles) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Needle mask and the two ends (v obtuse, w) of each cell's shortest edge.

    The shortest edge of a cell is opposite its smallest angle; the cell is a needle when
    that edge is under half the next shortest (sine rule: sin(a_min) < sin(a_mid) / 2), as
    opposed to a sliver (a particle near the segment of two others, two small angles).
    """
    order = np.argsort(angles, axis=1)  # smallest, middle, largest
    rows = np.arange(flat_cells.shape[0])
    a_min = np.radians(angles[rows, order[:, 0]])
    a_mid = np.radians(angles[rows, order[:, 1]])
    v, w = flat_cells[rows, order[:, 2]], flat_cells[rows, order[:, 1]]
    return np.sin(a_min) < 0.5 * np.sin(a_mid), v, w


def _needle_ends(flat_cells, angles, on_boundary) -> np.ndarray:
    """Interior particles w of needles (``_needles``) whose obtuse end v is on the boundary."""
    if flat_cells.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    needle, v, w = _needles(flat_cells, angles)
    return np.asarray(w[needle & on_boundary[v] & ~on_boundary[w]], dtype=np.int64)


def _needles_on_the_contour(flat_cells, angles, on_boundary) -> np.ndarray:
    """Mask of the needles (``_needles``) whose short edge has both ends on the boundary."""
    if flat_cells.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    needle, v, w = _needles(flat_cells, angles)
    return needle & on_boundary[v] & on_boundary[w]


def _near_contour(points, flat_cells, boundary, on_boundary, clearance) -> np.ndarray:
    """Interior vertices of ``flat_cells`` closer than ``clearance`` L to a boundary side.

    For each cell with one interior vertex p and a side (a, b) that is a boundary edge of
    length L: p when its distance to the line a-b is below clearance L.
    """
    edges = {(int(a), int(b)) for a, b in boundary} | {(int(b), int(a)) for a, b in boundary}
    out = []
    for cell in flat_cells:
        inner = [k for k in range(3) if not on_boundary[cell[k]]]
        if len(inner) != 1:
            continue
        p = int(cell[inner[0]])
        a, b = int(cell[(inner[0] + 1) % 3]), int(cell[(inner[0] + 2) % 3])
        if (a, b) not in edges:
            continue
        chord, r = points[b] - points[a], points[p] - points[a]
        length = float(np.hypot(*chord))
        if abs(chord[0] * r[1] - chord[1] * r[0]) < clearance * length * length:
            out.append(p)
    return np.unique(np.asarray(out, dtype=np.int64))


def _drop_particles(points, kept_cells, kept, boundary, nodal, drop):
    """Remove the particles ``drop`` and re-triangulate the cavity around them.

    Their nodal rows go with them; kept cells touching one join the cavity.  Returns the
    updated (points, kept_cells, kept, cavity, boundary, nodal).
    """
    alive = np.ones(points.shape[0], dtype=bool)
    alive[drop] = False
    renumber = np.full(points.shape[0], -1, dtype=np.int64)
    renumber[alive] = np.arange(int(alive.sum()))
    stay = np.all(alive[kept], axis=1)
    kept_cells, kept = kept_cells[stay], renumber[kept[stay]]
    points, boundary = points[alive], renumber[boundary]
    nodal = [rows[alive] for rows in nodal]
    try:
        cavity = cavity_triangulation(points, kept, boundary)
    except TriangulationError as err:
        raise RemeshError(str(err)) from None
    return points, kept_cells, kept, cavity, boundary, nodal


def _merge_coincident(
    points: np.ndarray, boundary: np.ndarray, tags: np.ndarray, fraction: float = 1e-3
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge boundary edges shorter than ``fraction`` of the median boundary edge.

    The edge (a, v) and the next one (v, b) become (a, b), with the tag of (v, b); v is
    returned among the merged particles (to be dropped).  Returns the new boundary, its tags
    and the merged particles.
    """
    lengths = np.linalg.norm(points[boundary[:, 1]] - points[boundary[:, 0]], axis=1)
    short = np.flatnonzero(lengths < fraction * np.median(lengths))
    if short.size == 0:
        return boundary, tags, np.zeros(0, dtype=np.int64)
    boundary, tags = boundary.copy(), tags.copy()
    keep = np.ones(boundary.shape[0], dtype=bool)
    merged: list[int] = []
    for e in short:
        if not keep[e] or keep.sum() <= 3:
            continue
        v = int(boundary[e, 1])
        outgoing = np.flatnonzero(keep & (boundary[:, 0] == v))
        if outgoing.size != 1 or v in merged:
            continue
        o = outgoing[0]
        boundary[e, 1] = boundary[o, 1]
        tags[e] = tags[o]
        keep[o] = False
        merged.append(v)
    return boundary[keep], tags[keep], np.unique(np.asarray(merged, dtype=np.int64))


def _turn(points: np.ndarray, a: int, v: int, b: int) -> float:
    """The angle (degrees) by which the contour a -> v -> b turns at v."""
    d1, d2 = points[v] - points[a], points[b] - points[v]
    cosine = float(d1 @ d2) / max(float(np.linalg.norm(d1) * np.linalg.norm(d2)), 1e-300)
    return float(np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))))


def _merge_ears(points: np.ndarray, boundary: np.ndarray, tags: np.ndarray,
                flat_cells: np.ndarray, obtuse: np.ndarray,
                straight: float = 5.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Merge the two boundary edges (a, v), (v, b) -> (a, b) at a sliver's boundary vertex v.

    v is merged (both edges with the same tag) when it is
    - the obtuse vertex of the sliver and the contour turns there by less than ``straight``
      degrees (a boundary particle on a nearly straight stretch: the ear of three collinear
      particles, or the apex of a fan of slivers under a finely split surface whose
      interior was not refined), or
    - the tip of an ear (the sliver's edges v-a and v-b are both boundary edges): a spike of
      the contour, a one-cell-thick flap of soil; removing the tip shaves it, as the
      alpha-shape of PFEM boundary recognition would.
    Neither neighbour of v may have been merged in the same pass (no run of merges making
    one long edge).  Returns the new boundary, its tags and the merged (now free) particles.
    """
    boundary, tags = boundary.copy(), tags.copy()
    keep = np.ones(boundary.shape[0], dtype=bool)
    merged: list[int] = []
    protected: set[int] = set()
    for cell, first in zip(flat_cells, obtuse):
        for k in (first, (first + 1) % 3, (first + 2) % 3):
            v = int(cell[k])
            others = {int(cell[(k + 1) % 3]), int(cell[(k + 2) % 3])}
            incoming = np.flatnonzero(keep & (boundary[:, 1] == v))
            outgoing = np.flatnonzero(keep & (boundary[:, 0] == v))
            if incoming.size != 1 or outgoing.size != 1 or keep.sum() <= 3 or others & set(merged):
                continue
            i, o = incoming[0], outgoing[0]
            a, b = int(boundary[i, 0]), int(boundary[o, 1])
            if tags[i] != tags[o] or a in merged or b in merged or v in protected:
                continue
            ear = {a, b} == others
            if not (ear or (k == first and _turn(points, a, v, b) < straight)):
                continue
            boundary[i, 1] = boundary[o, 1]
            keep[o] = False
            merged.append(v)
            protected.update((a, b))  # their edges just grew: not merged in this pass
            break
    return boundary[keep], tags[keep], np.unique(np.asarray(merged, dtype=np.int64))
