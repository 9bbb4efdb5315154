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
from dataclasses import dataclass, fields, replace

import numpy as np

from ..timing import timed
from .adapt import AdaptSettings, adapt, target_sizes
from .bodies import Bodies, BodyRules, body_rules
from .cloud import NodeCloud
from .geometry import (
    mean_edge_length_at_nodes,
    minimum_angles,
    polygon_area,
    shape_quality,
    signed_areas,
)
from .slivers import Cavity, SliverError, clean_slivers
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
    """When and how to remesh.

    The case's ``remeshing.*`` keys (``case.schema.RemeshingSpec`` documents them), the
    adaptation's thresholds and the load factor of a nominal step.
    """

    every: int
    min_angle: float
    min_quality: float
    mapping: str
    local: bool
    quality_angle: float
    fan_splits: bool
    adapt: AdaptSettings
    #: load factor of one nominal step (``refinement_indicator``; 0: no scaling)
    nominal_step: float = 0.0

    @classmethod
    def of(cls, spec, initial_nodes: int = 0, nominal_step: float = 0.0) -> RemeshSettings:
        """The settings of a ``remeshing`` spec; its ``max_nodes`` 0 is 4x ``initial_nodes``."""
        names = {f.name for f in fields(cls)} - {"adapt", "nominal_step"}
        adapt = AdaptSettings.of(spec, max_nodes=spec.max_nodes or 4 * initial_nodes)
        return cls(**{name: getattr(spec, name) for name in names}, adapt=adapt,
                   nominal_step=nominal_step)  # fmt: skip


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
        """Adapt, re-triangulate, clean, check, carry the state: one remesh attempt."""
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
        cav, kept_nodes, touched = self._triangulate(plan, points, cells, quality)
        # nodal rows of the new points: kept particles, then the plan's interpolated ones
        shapes = [values.shape[1:] for values in carried.node_arrays()]
        cav.nodal = [np.vstack([flat[kept_nodes], plan.interpolation @ flat])
                     for flat in (values.reshape(n, -1) for values in carried.node_arrays())]
        try:
            cav = clean_slivers(cav, s.adapt.sliver_angle, clearance=s.adapt.boundary_clearance)
        except SliverError as err:
            raise RemeshError(str(err)) from None
        rows = iter([values.reshape((-1, *shape)) for values, shape in zip(cav.nodal, shapes)])
        carried = carried.map_nodes(lambda _: next(rows))
        new_cells = cav.cells.astype(np.int64)
        angles_after = _check(cav, new_cells, quality, s.adapt.sliver_angle)
        carried, outside = _map_history(carried, points, cells, cav, reference_points,
                                        s.mapping)  # fmt: skip
        new = NodeCloud(cav.points, new_cells, cav.boundary, cav.tags, carried)
        report = RemeshReport(
            reason=reason,
            nodes_before=n,
            nodes_after=new.num_points,
            cells_before=cells.shape[0],
            cells_after=new_cells.shape[0],
            remeshed_cells=int(touched.sum()),
            min_angle_before=float(quality.min()),
            min_angle_after=float(angles_after.min()),
            min_quality_after=float(shape_quality(cav.points, new_cells).min()),
            removed=plan.removed_interior + plan.removed_boundary + cav.removed,
            inserted=plan.inserted_interior + plan.inserted_boundary,
            outside_points=outside,
            area_change=_area_change(points, cells, cav.points, new_cells),
            seconds=time.perf_counter() - tic,
        )  # fmt: skip
        return new, report

    def _triangulate(self, plan, points, cells, quality):
        """The plan's particles triangulated: (cavity, kept old particles, old cells rebuilt).

        Local remeshing: the cells the plan changes, the poorly shaped ones and one layer of
        neighbours are re-triangulated; every other cell (and its history) is kept.  An
        interior particle (almost) on a boundary edge that the triangulation cannot recover is
        dropped from the plan and the triangulation retried (at most 3 times).
        """
        s, n = self.settings, points.shape[0]
        for attempt in range(4):
            kept_nodes = np.flatnonzero(plan.keep)
            renumber = np.full(n + plan.new_points.shape[0], -1, dtype=np.int64)
            renumber[kept_nodes] = np.arange(kept_nodes.size)
            renumber[n:] = kept_nodes.size + np.arange(plan.new_points.shape[0])
            new_points = np.vstack([points[kept_nodes], plan.new_points])
            boundary = renumber[plan.boundary]
            if np.any(boundary < 0):
                raise RemeshError("a boundary edge lost a particle")
            fans = (_fans(plan, cells, new_points, renumber, quality, s)
                    if s.local and s.fan_splits else {})  # fmt: skip
            fanned = np.zeros(cells.shape[0], dtype=bool)
            fanned[list(fans)] = True
            touched = (plan.touched & ~fanned) | (quality < s.quality_angle)
            if s.local:
                patches = vertex_patches(cells, n)
                touched = (patches @ touched.astype(float)) > 0
            else:
                touched[:] = True
            fanned &= ~touched
            kept_cells = np.flatnonzero(~touched & ~fanned)
            kept = renumber[cells[kept_cells]]
            children = [(c, child) for c in np.flatnonzero(fanned) for child in fans[c]]
            if children:  # the fans keep their parent's Gauss-point state (``adapt.fan_cells``)
                kept_cells = np.concatenate([kept_cells, [c for c, _ in children]])
                kept = np.vstack([kept, np.array([child for _, child in children])])
                touched = touched | fanned
            try:
                cavity = cavity_triangulation(new_points, kept, boundary)
            except TriangulationError as err:
                blocker = _edge_blocker(new_points, boundary, err)
                if blocker is None or attempt == 3:
                    raise RemeshError(str(err)) from None
                _drop_from_plan(plan, cells, n, kept_nodes, blocker)
                continue
            cav = Cavity(new_points, kept_cells, kept, cavity, boundary, plan.boundary_tags, [])
            return cav, kept_nodes, touched
        raise AssertionError("unreachable")


def _fans(plan, cells, new_points, renumber, quality, s) -> dict:
    """Old cell -> its fan of children (new numbering), for the plan's fan cells of fair shape.

    The children of cell (a, b, o), its side a -> b split at p_1..p_k, are (a, p_1, o), ...,
    (p_k, b, o), counter-clockwise as the parent.  A fan is refused (the cell is then
    re-triangulated) where a child would be a cell this remesh rebuilds: an angle below
    ``quality_angle`` (or ``sliver_angle``).
    """
    fans = {}
    for c, chain in plan.fans.items():
        if quality[c] < s.quality_angle:
            continue
        cell = cells[c]
        k = int(np.flatnonzero(cell == chain[0])[0])
        apex = renumber[cell[(k + 2) % 3]]
        pieces = renumber[chain]
        if np.any(pieces < 0) or apex < 0:
            continue
        children = np.array([(pieces[i], pieces[i + 1], apex) for i in range(len(pieces) - 1)])
        if minimum_angles(new_points, children).min() < max(s.quality_angle, s.adapt.sliver_angle):
            continue
        fans[c] = children
    return fans


def _check(cav: Cavity, new_cells: np.ndarray, quality: np.ndarray,
           sliver_angle: float) -> np.ndarray:  # fmt: skip
    """The new mesh's smallest angle per cell, after checking that it is a valid mesh.

    Raises RemeshError if it does not fill its boundary with positive cells, leaves a
    particle in no cell or repeats one in a cell; WorseMeshError if it made a cell flatter
    than half ``sliver_angle`` and than the old mesh's worst.
    """
    points = cav.points
    areas = signed_areas(points, new_cells)
    new_area, enclosed = float(np.sum(areas)), polygon_area(points, cav.boundary)
    if abs(new_area - enclosed) > 1e-9 * abs(enclosed) or np.any(areas <= 0):
        raise RemeshError(f"triangulated area {new_area:.6g} != enclosed {enclosed:.6g}")
    used = np.zeros(points.shape[0], dtype=bool)
    used[new_cells.ravel()] = True
    if not used.all():  # a particle in no cell would break the mesh distribution
        raise RemeshError(f"{int((~used).sum())} particle(s) in no cell, e.g. at "
                          f"{points[np.flatnonzero(~used)[0]]}")  # fmt: skip
    if np.any(np.sort(new_cells, axis=1)[:, 1:] == np.sort(new_cells, axis=1)[:, :-1]):
        raise RemeshError("a cell repeats a particle")
    angles = minimum_angles(points, new_cells)
    worst = int(np.argmin(angles))
    if angles[worst] < min(0.5 * sliver_angle, float(quality.min())):
        where = points[new_cells[worst]].mean(axis=0)
        raise WorseMeshError(f"it made a {angles[worst]:.2g} degree cell at "
                             f"({where[0]:.4g}, {where[1]:.4g}), the old mesh's smallest "
                             f"angle is {quality.min():.3g}")  # fmt: skip
    return angles


def _area_change(points, cells, new_points, new_cells) -> float:
    """Relative change of the triangulated area."""
    old_area = float(np.sum(signed_areas(points, cells)))
    return (float(np.sum(signed_areas(new_points, new_cells))) - old_area) / old_area


def _map_history(carried, points, cells, cav: Cavity, reference_points, mapping: str):
    """(The state with its Gauss-point fields on the new cells, points mapped from outside).

    Kept cells keep theirs, cavity cells are mapped (``transfer``); the count is of the new
    Gauss points that lay outside the old mesh.
    """
    gauss = carried.material + carried.kinematic
    mapped, outside = transfer_cell_data(
        points, cells, cav.points, cav.cavity, reference_points,
        {k: f.values for k, f in enumerate(gauss)}, {k: f.kind for k, f in enumerate(gauss)},
        mapping,
    )  # fmt: skip
    gauss = [replace(f, values=np.concatenate([f.values[cav.kept_cells], mapped[k]]))
             for k, f in enumerate(gauss)]  # fmt: skip
    split = len(carried.material)
    return replace(carried, material=tuple(gauss[:split]),
                   kinematic=tuple(gauss[split:])), outside  # fmt: skip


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
        plan.fans = {c: chain for c, chain in plan.fans.items()
                     if old not in chain and old not in cells[c]}  # fmt: skip
        return
    j = k - kept_nodes.size
    rows = np.setdiff1d(np.arange(plan.new_points.shape[0]), [j])
    plan.new_points = plan.new_points[rows]
    plan.interpolation = plan.interpolation[rows]
    plan.boundary = np.where(plan.boundary > n + j, plan.boundary - 1, plan.boundary)
    plan.fans = {c: np.where(chain > n + j, chain - 1, chain)
                 for c, chain in plan.fans.items() if n + j not in chain}  # fmt: skip
    plan.inserted_interior -= 1
