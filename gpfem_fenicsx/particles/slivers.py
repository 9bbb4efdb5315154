"""Cleaning the slivers a constrained re-triangulation leaves (rank 0, arrays only).

A :class:`Cavity` is the new triangulation while it is cleaned: the particles, the kept old
cells (and their old indices, whose history they keep), the re-triangulated cavity, the
oriented tagged boundary and the particles' nodal rows.  :func:`clean_slivers` sweeps it
until no cell is flatter than ``sliver_angle``; each rule is a function below.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .geometry import cell_angles, signed_areas
from .triangulate import TriangulationError, cavity_triangulation


class SliverError(RuntimeError):
    """The cavity around dropped particles could not be re-triangulated."""


@dataclass
class Cavity:
    """A new triangulation being cleaned.

    Attributes:
        points: (n, 2) particles.
        kept_cells: (k,) old indices of the kept cells (their history is kept).
        kept: (k, 3) the kept cells in the new numbering.
        cavity: (c, 3) the re-triangulated cells (their history is mapped).
        boundary: (b, 2) oriented boundary edges.
        tags: (b,) their tags.
        nodal: per nodal field, its (n, c) rows.
        removed: particles the cleaning dropped so far.
    """

    points: np.ndarray
    kept_cells: np.ndarray
    kept: np.ndarray
    cavity: np.ndarray
    boundary: np.ndarray
    tags: np.ndarray
    nodal: list
    removed: int = 0

    @property
    def cells(self) -> np.ndarray:
        """Kept cells, then the cavity's."""
        return np.vstack([self.kept, self.cavity])


def clean_slivers(cav: Cavity, sliver_angle: float, passes: int = 32,
                  clearance: float = 0.3) -> Cavity:  # fmt: skip
    """Clean the new cells flatter than ``sliver_angle`` (degrees).

    A constrained re-triangulation can leave a sliver where a particle sits almost on the
    segment between two others.  Boundary particles pushed onto one spot (two onto a tool's
    corner) are merged first (``_merge_coincident``).  Then, by the kind of each sliver's
    obtuse vertex v (``_drops``, ``_merges``, ``_release_or_flip``):
    1. v interior: v is dropped (its nodal values go with it; the others are unchanged) and
       the cells around it are re-triangulated; kept cells that touch it join the cavity
       (their history is then mapped).
    1b. v on the boundary and the cell a needle (its shortest edge, v to w, under half the
       next one: two particles close together and a far third, e.g. 103-73-4 degrees where
       a refined surface patch meets a coarse particle at the piston sampler's heave): w is
       dropped if it is interior.
    2b. v on the boundary and the sliver's third vertex an interior particle closer than
       ``clearance`` times the sliver's boundary edge to it (a centroid inserted next to a
       long surface edge: a 3 degree cell at the piston sampler's heaving surface): that
       particle is dropped, as ``adapt`` drops old particles that close to the contour.
    2. v on the boundary and the sliver an ear (both its edges at v are boundary edges with
       one tag: v was inserted on a straight stretch of the contour, and the triangulator
       closed the three collinear particles into a flat cell), or an ear at another vertex
       (a spike of the contour): that tip is dropped and its two boundary edges merged; the
       contour loses the ear's area (a sliver).
    2c. after the first sweep: a needle flatter than half ``sliver_angle`` (which the
       remesher would refuse) whose shortest edge is a boundary edge (a far interior
       particle fanned to a finely split straight surface, the piston sampler's heave): v is
       merged if the contour turns there by under 5 degrees.
    3. otherwise (v on the boundary, the sliver against a kept cell or a poor cavity cell):
       the kept cells across the sliver's long edge join the cavity, or else that edge is
       flipped (``_flip_ears``), so that v connects inward.
    The sweeps repeat (up to ``passes``) until no cell is flatter than ``sliver_angle``:
    where a refined patch meets coarse particles each drop can leave a new needle (the piston
    sampler's refinement front needed 12 sweeps, and its remesh was refused after 8).

    Raises:
        SliverError: a cavity could not be re-triangulated.
    """
    boundary, tags, doubled = _merge_coincident(cav.points, cav.boundary, cav.tags)
    cav = replace(cav, boundary=boundary, tags=tags)
    if doubled.size:
        cav = _drop_particles(cav, doubled)
    for sweep in range(passes):
        cells = cav.cells
        angles = cell_angles(cav.points, cells)
        flat = np.flatnonzero(angles.min(axis=1) < sliver_angle)
        if flat.size == 0:
            break
        obtuse = np.argmax(angles[flat], axis=1)
        drop = _drops(cav, cells[flat], angles[flat], obtuse, clearance)
        if drop.size == 0:
            drop = _merges(cav, cells[flat], angles[flat], obtuse, sweep, sliver_angle)
        if drop.size == 0:
            if not _release_or_flip(cav, flat, obtuse):
                break
            continue
        cav = _drop_particles(cav, drop)
    return cav


def _on_boundary(cav: Cavity) -> np.ndarray:
    on_boundary = np.zeros(cav.points.shape[0], dtype=bool)
    on_boundary[cav.boundary.ravel()] = True
    return on_boundary


def _drops(cav: Cavity, flat_cells, angles, obtuse, clearance) -> np.ndarray:
    """Rules 1, 1b and 2b: the interior particles to drop."""
    on_boundary = _on_boundary(cav)
    vertices = flat_cells[np.arange(flat_cells.shape[0]), obtuse]
    needle_ends = _needle_ends(flat_cells, angles, on_boundary)
    drop = np.unique(np.concatenate([vertices[~on_boundary[vertices]], needle_ends]))
    if drop.size == 0 and clearance > 0:
        drop = _near_contour(cav.points, flat_cells, cav.boundary, on_boundary, clearance)
    return drop


def _merges(cav: Cavity, flat_cells, angles, obtuse, sweep: int, sliver_angle: float):
    """Rules 2 and 2c: boundary particles merged out of the contour (``cav.boundary`` updated).

    Straight-contour merges only in the first sweep (each halves a fan's surface; a wider
    turn than 5 deg, or the first boundary sweep instead of the first sweep, took the tapered
    sampler less far), except at needles on a boundary edge.
    """
    on_boundary = _on_boundary(cav)
    needle = _needles_on_the_contour(flat_cells, angles, on_boundary)
    needle &= angles.min(axis=1) < 0.5 * sliver_angle  # those the check refuses
    chosen, straight = np.ones(flat_cells.shape[0], dtype=bool), 5.0 if sweep == 0 else 0.0
    if sweep > 0 and needle.any():
        chosen, straight = needle, 5.0
    cav.boundary, cav.tags, merged = _merge_ears(cav.points, cav.boundary, cav.tags,
                                                 flat_cells[chosen], obtuse[chosen],
                                                 straight)  # fmt: skip
    return merged


def _release_or_flip(cav: Cavity, flat: np.ndarray, obtuse: np.ndarray) -> bool:
    """Rule 3: the kept cells across the slivers join the cavity, or their edges are flipped.

    False when neither applies (the cleaning stops).
    """
    cells = cav.cells
    release = _kept_across(cav.kept, cells[flat], obtuse)
    if release.any():
        cav.kept_cells, cav.kept = cav.kept_cells[~release], cav.kept[~release]
        cav.cavity = _retriangulate(cav.points, cav.kept, cav.boundary)
        return True
    flipped = _flip_ears(cav.points, cav.cavity, flat - cav.kept.shape[0], obtuse)
    if flipped is None:
        return False
    cav.cavity = flipped
    return True


def _retriangulate(points, kept, boundary) -> np.ndarray:
    try:
        return cavity_triangulation(points, kept, boundary)
    except TriangulationError as err:
        raise SliverError(str(err)) from None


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


def _drop_particles(cav: Cavity, drop: np.ndarray) -> Cavity:
    """Remove the particles ``drop`` and re-triangulate the cavity around them.

    Their nodal rows go with them; kept cells touching one join the cavity.
    """
    alive = np.ones(cav.points.shape[0], dtype=bool)
    alive[drop] = False
    renumber = np.full(cav.points.shape[0], -1, dtype=np.int64)
    renumber[alive] = np.arange(int(alive.sum()))
    stay = np.all(alive[cav.kept], axis=1)
    points, boundary = cav.points[alive], renumber[cav.boundary]
    kept = renumber[cav.kept[stay]]
    return Cavity(points, cav.kept_cells[stay], kept, _retriangulate(points, kept, boundary),
                  boundary, cav.tags, [rows[alive] for rows in cav.nodal],
                  cav.removed + int(drop.size))  # fmt: skip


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
