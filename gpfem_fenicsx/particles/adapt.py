"""h-adaptivity of the node cloud: which particles to remove and where to insert new ones.

Rules (G-PFEM, Monforte et al 2017; Kratos DelaunayMeshing), with the target size h_t of a
particle = ``min_size`` where the soil yields (the plastic indicator of a cell around it is
above the threshold), ``contact_size`` (default ``min_size``) where it touches a rigid body,
and its initial mesh size elsewhere:

- removal of an interior particle closer than ``remove_fraction`` h_t to another particle
  (crowding, and coarsening back in elastic regions), greedy from the shortest edge, never
  two neighbours in one pass;
- removal of an interior particle closer than ``boundary_clearance`` times the contour's
  spacing to a boundary edge (it would make a sliver against the contour): the edge's length,
  or the particle's target where the edge is longer (a stretched contour is split to about
  the target, so its length says nothing of the spacing);
- removal of the obtuse vertex of every cell flatter than ``sliver_angle``: an interior
  particle, or a boundary particle between two edges of one tag (its edges merge);
- merging of crowded boundary particles between two edges of the same boundary tag that turn
  by less than ``boundary_angle`` (degrees): straight walls, the symmetry axis; and of
  particles squeezed closer than ``remove_fraction`` h_t / 2 where the contour turns by less
  than 45 degrees (round a tool's tip);
- insertion at the centroid of yielding cells larger than 1.5 ``min_size``, largest
  indicator first, while the node count stays below ``max_nodes``;
- splitting of boundary edges longer than 2 h_t into pieces graded between the two ends'
  targets (``graded_piece_count``), at most max(1, 2 L / d) with d the depth of the cell
  under the edge (``interior_piece_limit``): the stretched contour beside a footing, and the
  soil surface under a body.

New particles interpolate the nodal fields linearly (the mean of the parent cell's or
edge's nodes), so nodal data never need a search.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np
from scipy.sparse import csr_matrix
from scipy.spatial import cKDTree

from .geometry import cell_angles, cell_sizes, directed_side_lookup, unique_edges


@dataclass(frozen=True)
class AdaptSettings:
    """Thresholds of the removal, merge, split and insertion passes.

    The first group are the case's ``remeshing.*`` keys of the same names, documented once in
    ``case.schema.RemeshingSpec`` (``max_nodes`` there 0 means 4x the initial particles; here
    0 means no limit); the rest are fixed rules, documented here.
    """

    min_size: float
    refine_threshold: float
    remove_fraction: float
    boundary_clearance: float
    boundary_angle: float
    max_nodes: int
    refine_contact: bool
    contact_size: float
    sliver_angle: float
    wrap_tolerance: float
    wrap_bodies: bool
    #: degrees: a boundary particle where the contour turns by more is a corner, never merged
    #: as a sliver's vertex or one of a squeezed pair (``merge_boundary``)
    corner_turn: float = 45.0
    #: boundary particles closer than this times remove_fraction h_t are a squeezed pair
    squeeze_fraction: float = 0.5
    #: boundary edges longer than this times their ends' smaller target are split
    split_factor: float = 2.0
    #: yielding cells larger than this times min_size get a particle at their centroid
    insert_size_factor: float = 1.5

    @classmethod
    def of(cls, spec, **changes) -> AdaptSettings:
        """The settings of a ``remeshing`` spec (the fields it names), with ``changes``."""
        names = {f.name for f in fields(cls)}
        values = {name: getattr(spec, name) for name in names if hasattr(spec, name)}
        return cls(**{**values, **changes})


@dataclass
class Adaptation:
    """The result: kept old particles, new particles with their interpolation, new boundary."""

    keep: np.ndarray  # (n_old,) bool
    new_points: np.ndarray  # (n_new, 2)
    interpolation: csr_matrix  # (n_new, n_old) weights of the new particles' nodal values
    boundary: np.ndarray  # (k, 2) oriented edges, in the old particles' numbering + n_old + j
    boundary_tags: np.ndarray
    #: (m,) old cells the plan changes: a removed vertex, a centroid insertion, a split side
    touched: np.ndarray | None = None
    #: old cells whose only change is one boundary side split on its chord: cell -> the side's
    #: chain a, new particles..., b (old numbering, new ones n_old + j), see ``fan_cells``
    fans: dict = field(default_factory=dict)
    removed_interior: int = 0
    removed_boundary: int = 0
    inserted_interior: int = 0
    inserted_boundary: int = 0


def target_sizes(cells, num_points, plastic_cells, base_size, min_size):
    """h_t per particle: ``min_size`` at the nodes of yielding cells, else ``base_size``."""
    target = np.array(base_size, dtype=float, copy=True)
    if min_size > 0 and np.any(plastic_cells):
        nodes = np.unique(cells[plastic_cells].ravel())
        target[nodes] = np.minimum(target[nodes], min_size)
    return target


def graded_piece_count(length, h_start, h_end):
    """N = int_0^L ds / h(s) for a size varying linearly from h_start to h_end over L.

    N = L ln(h_end / h_start) / (h_end - h_start), and L / h where the two are equal.  The
    number of pieces that resolve both ends' targets without the fan of slivers a uniform
    split at the smaller one leaves above coarse interior particles (a 21 mm surface edge
    between targets of 0.94 and 13 mm: 23 pieces uniform, 5 graded).
    """
    length = np.asarray(length, float)
    h_start = np.asarray(h_start, float)
    h_end = np.asarray(h_end, float)
    ratio = h_end / h_start
    close = np.abs(ratio - 1.0) < 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        graded = length * np.log(ratio) / (h_end - h_start)
    return np.where(close, length / h_start, graded)


def graded_split(pieces: int, h_start: float, h_end: float) -> np.ndarray:
    """Fractions 0 < w_1 < ... < w_{N-1} < 1 of the split points of an edge into N pieces.

    Equal increments of int ds / h for h linear in s: h(w_k) = h_start (h_end / h_start)^(k/N)
    (piece sizes in geometric progression), w_k = (h(w_k) - h_start) / (h_end - h_start);
    equal pieces when the two targets agree.
    """
    k = np.arange(1, pieces) / pieces
    if abs(h_end / h_start - 1.0) < 1e-9:
        return k
    return (h_start * (h_end / h_start) ** k - h_start) / (h_end - h_start)


def side_apex_depth(points, cells, boundary):
    """For each directed boundary edge (a, b): the apex of the cell on it, its depth, the length.

    The apex is the cell's vertex opposite the edge (-1 where no cell has the edge: two
    merged edges) and its depth the distance from the chord's line, |(b - a) x (p - a)| / L
    (0 where there is no apex).
    """
    side_cell, side_k = directed_side_lookup(cells, boundary, points.shape[0])
    start, end = points[boundary[:, 0]], points[boundary[:, 1]]
    chord = end - start
    length = np.linalg.norm(chord, axis=1)
    apex = np.where(side_cell >= 0, cells[np.maximum(side_cell, 0), (side_k + 2) % 3], -1)
    r = points[np.maximum(apex, 0)] - start
    depth = np.abs(chord[:, 0] * r[:, 1] - chord[:, 1] * r[:, 0]) / np.maximum(length, 1e-300)
    return apex, np.where(apex >= 0, depth, 0.0), length


def interior_piece_limit(points, cells, boundary) -> np.ndarray:
    """The most pieces each boundary edge may be split into over the cell under it.

    N_max = max(1, floor(2 L / d)), with L the edge's length and d the distance of the
    opposite vertex of the cell on the edge from the chord (``side_apex_depth``): the new
    particles are joined to the interior through that cell, so N pieces make a fan whose
    angles at the apex are about atan(L / (N d)); N_max keeps them above about 25 degrees,
    and an edge shorter than the cell under it is deep is not split.  A boundary refined
    faster than the interior under it (a heaving surface entering the plastic zone: 15
    pieces of min_size over an interior particle 10 mm deep) left a fan of 4-degree
    slivers that the remesh rebuilt every step and that stopped the 20 degree shoe; a floor
    of 2 pieces rebuilt the fan by halving the edges at every remesh.  The interior refines
    by centroid insertion, so the edge is split further at the next remeshes.  No limit (a
    large number) for an edge no cell has (two merged edges).
    """
    apex, depth, length = side_apex_depth(points, cells, boundary)
    limit = np.full(boundary.shape[0], np.iinfo(np.int64).max // 2, dtype=np.int64)
    has = np.flatnonzero(apex >= 0)
    ratio = np.floor(np.minimum(2.0 * length[has] / np.maximum(depth[has], 1e-300), limit[has]))
    limit[has] = np.maximum(1, ratio).astype(np.int64)
    return limit


def _boundary_neighbours(boundary: np.ndarray, n: int):
    """For each boundary node: incoming edge index and outgoing edge index (-1 if none)."""
    incoming = np.full(n, -1, dtype=np.int64)
    outgoing = np.full(n, -1, dtype=np.int64)
    incoming[boundary[:, 1]] = np.arange(boundary.shape[0])
    outgoing[boundary[:, 0]] = np.arange(boundary.shape[0])
    return incoming, outgoing


def _turn_angle(points, boundary, incoming, outgoing, nodes):
    """Angle (degrees) by which the boundary turns at each of ``nodes``."""
    a = points[boundary[incoming[nodes], 0]]
    b = points[nodes]
    c = points[boundary[outgoing[nodes], 1]]
    u, v = b - a, c - b
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    dot = np.einsum("ij,ij->i", u, v)
    return np.degrees(np.abs(np.arctan2(cross, dot)))


def _clean_wrap(points, a: int, b: int, candidates: np.ndarray, tree) -> bool:
    """Whether particles projected onto a body keep the split boundary a simple path.

    They must advance along the chord a -> b in order, and none may come closer to an
    existing particle (other than a and b) than a third of their spacing: a projected
    particle landing on particles already lying on the body's face would make a zero-width
    spike of the boundary that the constrained triangulation cannot recover.
    """
    chord = points[b] - points[a]
    path = np.vstack([points[a], candidates, points[b]])
    if np.any(np.diff(path @ chord) <= 0.0):
        return False
    spacing = np.linalg.norm(chord) / (candidates.shape[0] + 1)
    for point in candidates:
        for k in tree.query_ball_point(point, spacing / 3.0):
            if k != a and k != b:
                return False
    return True


def _wrapped_chords(points, boundary, h_edge, on_boundary, removed, wrap, tolerance):
    """(edge, new particles along the tool's outline) for the chords a tool protrudes through.

    The outline from ``wrap`` is resampled at equal arc length, round(L / h) pieces (at least
    two, so the corner gets a particle).  Interior particles within a third of that spacing
    of a new particle are removed (marked in ``removed``); a boundary particle there (another
    stretch of the contour) vetoes the wrap, which would fold the boundary.
    """
    alive = np.flatnonzero(~removed)
    tree = cKDTree(points[alive])
    out = []
    for e, path, height in wrap(points[boundary[:, 0]], points[boundary[:, 1]]):
        h = h_edge[e]
        if height <= tolerance * h:
            continue
        steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
        along = np.concatenate([[0.0], np.cumsum(steps)])
        pieces = max(2, int(np.rint(along[-1] / h)))
        s = along[-1] * np.arange(1, pieces) / pieces
        chain_points = np.column_stack([np.interp(s, along, path[:, 0]),
                                        np.interp(s, along, path[:, 1])])  # fmt: skip
        spacing = along[-1] / pieces
        a, b = boundary[e]
        near = set()
        for hits in tree.query_ball_point(chain_points, spacing / 3.0):
            near.update(int(alive[k]) for k in hits)
        near -= {int(a), int(b)}
        if any(on_boundary[k] for k in near):
            continue
        removed[list(near)] = True
        out.append((e, chain_points))
    return out


class _Work:
    """The state one adaptation's passes share (``adapt``).

    The old cloud, the removals so far, the new particles and the boundary being rebuilt.
    """

    def __init__(self, points, cells, boundary, boundary_tags, target, in_contact, settings):
        self.points, self.cells, self.settings = points, cells, settings
        self.n = n = points.shape[0]
        self.target = target
        self.in_contact = in_contact
        self.on_boundary = np.zeros(n, dtype=bool)
        self.on_boundary[boundary.ravel()] = True
        self.removed = np.zeros(n, dtype=bool)
        #: neighbours of a removed particle: not removed in the same remesh
        self.protected = np.zeros(n, dtype=bool)
        self.boundary, self.boundary_tags = boundary, boundary_tags
        #: the cell on each boundary edge: its opposite vertex, that vertex's depth, the length
        self.apex, self.apex_depth, self.chord_length = side_apex_depth(points, cells, boundary)
        self.removed_boundary = 0
        #: new particles and the (row, old particle, weight) entries of their interpolation
        self.new_points: list = []
        self.rows: list = []
        self.cols: list = []
        self.weights: list = []
        self.inserted_interior = self.inserted_boundary = 0
        self.budget = np.inf
        #: boundary edges (a, b) that were split (their old cells are rebuilt)
        self.split_sides: list = []
        #: the chains (a, new particles..., b) of the splits whose particles lie on the chord
        self.chord_chains: list = []

    def set_budget(self) -> None:
        """The particle budget left for insertions (``max_nodes``), after the removals."""
        if self.settings.max_nodes > 0:
            self.budget = max(self.settings.max_nodes - (self.n - int(self.removed.sum())), 0)

    def insert(self, point, parents, weights) -> int | None:
        """Add a particle interpolating ``parents`` with ``weights``; None over the budget."""
        if len(self.new_points) >= self.budget:
            return None
        j = self.n + len(self.new_points)
        self.new_points.append(point)
        self.rows.extend([j - self.n] * len(parents))
        self.cols.extend(parents)
        self.weights.extend(weights)
        return j


def contact_targets(work: _Work) -> None:
    """Particles touching a rigid body take the target ``contact_size`` (default min_size)."""
    s = work.settings
    contact_size = s.contact_size or s.min_size
    if s.refine_contact and contact_size > 0:
        work.target = np.array(work.target, dtype=float, copy=True)
        touching = np.asarray(work.in_contact, dtype=bool)
        work.target[touching] = np.minimum(work.target[touching], contact_size)


def remove_crowded(work: _Work) -> None:
    """Interior particles closer than ``remove_fraction`` h_t to another go.

    Shortest edge first; the neighbours of a removed particle stay.
    """
    points, cells, target = work.points, work.cells, work.target
    edges, _ = unique_edges(cells)
    length = np.linalg.norm(points[edges[:, 1]] - points[edges[:, 0]], axis=1)
    adjacency = csr_matrix((np.ones(2 * edges.shape[0]),
                            (edges.ravel(), edges[:, ::-1].ravel())),
                           shape=(work.n, work.n))  # fmt: skip
    ratio = length / np.minimum(target[edges[:, 0]], target[edges[:, 1]])
    for e in np.argsort(ratio, kind="stable"):
        if ratio[e] >= work.settings.remove_fraction:
            break
        a, b = edges[e]
        if work.removed[a] or work.removed[b]:
            continue
        choices = [v for v in (b, a) if not work.on_boundary[v] and not work.protected[v]]
        if choices:
            node = choices[0]
            work.removed[node] = True
            neighbours = slice(adjacency.indptr[node], adjacency.indptr[node + 1])
            work.protected[adjacency.indices[neighbours]] = True


def remove_near_boundary(work: _Work) -> None:
    """Interior particles too close to a boundary edge go.

    The particle opposite an edge goes when closer than ``boundary_clearance`` times the
    contour's spacing: the edge's length or, for an edge longer than the particle's target (a
    stretched contour, split below), the target.
    """
    for i in np.flatnonzero(work.apex >= 0):
        opposite = int(work.apex[i])
        if work.on_boundary[opposite] or work.removed[opposite]:
            continue
        spacing = min(work.chord_length[i], work.target[opposite])
        if work.apex_depth[i] < work.settings.boundary_clearance * spacing:
            work.removed[opposite] = True


def remove_sliver_vertices(work: _Work) -> np.ndarray:
    """The obtuse vertex of every cell flatter than ``sliver_angle``.

    Interior ones go here; returns the (n,) mask of the boundary ones (``merge_boundary``).
    """
    angles = cell_angles(work.points, work.cells)
    slivers = np.flatnonzero(angles.min(axis=1) < work.settings.sliver_angle)
    obtuse = work.cells[slivers, np.argmax(angles[slivers], axis=1)]
    for v in obtuse:
        if not work.on_boundary[v] and not work.removed[v]:
            work.removed[v] = True
    sliver_boundary = np.zeros(work.n, dtype=bool)
    sliver_boundary[obtuse[work.on_boundary[obtuse]]] = True
    return sliver_boundary


def remove_deep_interior(work: _Work, deep: np.ndarray) -> None:
    """Interior particles driven into a rigid body (``deep``) go."""
    work.removed[deep & ~work.on_boundary] = True


def merge_boundary(work: _Work, sliver_boundary: np.ndarray, deep: np.ndarray) -> None:
    """Boundary particles removed by merging their two edges, most crowded first.

    Eligible: between two edges of one tag where the contour turns by less than
    ``boundary_angle`` (straight walls, the axis); the obtuse vertex of a sliver where it turns
    by less than ``corner_turn`` and the particle touches no body (the footing base stays);
    two particles squeezed closer than ``squeeze_fraction`` ``remove_fraction`` h_t where it
    turns by less than ``corner_turn`` (soil flowing round a tool's tip pushed two contact
    particles to 0.05 mm apart: a 0.7 degree needle under the piston sampler's tip that no
    remesh repaired); and a particle deep inside a body whatever its tags (first, whatever
    the remove fraction).  The neighbours of a merged particle stay.
    """
    points, target, s = work.points, work.target, work.settings
    boundary, boundary_tags, chord_length = work.boundary, work.boundary_tags, work.chord_length
    incoming, outgoing = _boundary_neighbours(boundary, work.n)
    candidates = np.flatnonzero(work.on_boundary & (incoming >= 0) & (outgoing >= 0))
    same_tag = boundary_tags[incoming[candidates]] == boundary_tags[outgoing[candidates]]
    candidates = candidates[same_tag | deep[candidates]]
    turn = _turn_angle(points, boundary, incoming, outgoing, candidates)
    flat_sliver = (sliver_boundary[candidates] & (turn < s.corner_turn)
                   & ~work.in_contact[candidates])  # fmt: skip
    flat_sliver |= deep[candidates]
    shortest = np.minimum(chord_length[incoming[candidates]], chord_length[outgoing[candidates]])
    squeezed = ((shortest < s.squeeze_fraction * s.remove_fraction * target[candidates])
                & (turn < s.corner_turn))  # fmt: skip
    eligible = (turn < s.boundary_angle) | flat_sliver | squeezed
    candidates, flat_sliver = candidates[eligible], flat_sliver[eligible]
    shortest = shortest[eligible]
    crowd = np.where(flat_sliver, 0.0, shortest / target[candidates])
    crowd = np.where(deep[candidates], -1.0, crowd)
    keep_edge = np.ones(boundary.shape[0], dtype=bool)
    new_boundary = boundary.copy()
    removed, protected = work.removed, work.protected
    for j in np.argsort(crowd, kind="stable"):
        if crowd[j] >= s.remove_fraction:
            break
        node = candidates[j]
        e_in, e_out = incoming[node], outgoing[node]
        prev, nxt = new_boundary[e_in, 0], new_boundary[e_out, 1]
        if removed[prev] or removed[nxt] or protected[node] or prev == nxt:
            continue
        removed[node] = True
        protected[[prev, nxt]] = True
        work.removed_boundary += 1
        new_boundary[e_in, 1] = nxt  # the incoming edge now ends at the next node
        keep_edge[e_out] = False
        outgoing[prev] = e_in
        incoming[nxt] = e_in
    work.boundary = new_boundary[keep_edge]
    work.boundary_tags = boundary_tags[keep_edge]


def split_boundary(work: _Work, forbidden=None, project=None, wrap=None) -> None:
    """Long boundary edges split, and chords a tool's corner protrudes through wrapped.

    An edge longer than ``split_factor`` times the smaller target of its two ends is split
    into pieces graded from one end's target to the other's (``graded_piece_count``), at most
    ``interior_piece_limit`` of them.  With ``wrap``, a chord a tool's corner protrudes through
    by more than ``wrap_tolerance`` of its target goes round the corner first
    (``_wrapped_chords``).  With ``project`` the new particles are moved onto the bodies (a
    split whose particles would fold the contour is skipped); else, with ``forbidden``, a
    split with a particle inside a body is skipped.
    """
    points, s = work.points, work.settings
    new_boundary, new_tags = work.boundary, work.boundary_tags
    edge_length = np.linalg.norm(points[new_boundary[:, 1]] - points[new_boundary[:, 0]], axis=1)
    h_start, h_end = work.target[new_boundary[:, 0]], work.target[new_boundary[:, 1]]
    h_edge = np.minimum(h_start, h_end)
    pieces = np.where(edge_length > s.split_factor * h_edge,
                      np.maximum(np.rint(graded_piece_count(edge_length, h_start, h_end)), 2),
                      1).astype(int)  # fmt: skip
    pieces = np.minimum(pieces, interior_piece_limit(points, work.cells, new_boundary))
    split_edges, split_tags = [], []

    def split_edge(e, chain_points, fractions):
        """Replace edge e = (a, b) by a, chain_points..., b, interpolated along the chord."""
        a, b = new_boundary[e]
        work.split_sides.append((a, b))
        chain = [a]
        for point, w in zip(chain_points, fractions):
            j = work.insert(point, [a, b], [1.0 - w, w])
            if j is None:
                break
            chain.append(j)
            work.inserted_boundary += 1
        chain.append(b)
        ab = points[b] - points[a]
        offsets = [abs(ab[0] * (p[1] - points[a][1]) - ab[1] * (p[0] - points[a][0]))
                   for p in chain_points[: len(chain) - 2]]  # fmt: skip
        if len(chain) > 2 and max(offsets) <= 1e-12 * float(ab @ ab):
            work.chord_chains.append(chain)
        new_boundary[e] = chain[:2]
        for k in range(1, len(chain) - 1):
            split_edges.append(chain[k : k + 2])
            split_tags.append(new_tags[e])

    if wrap is not None:
        for e, chain_points in _wrapped_chords(points, new_boundary, h_edge, work.on_boundary,
                                               work.removed, wrap, s.wrap_tolerance):  # fmt: skip
            a, b = new_boundary[e]
            pieces[e] = 1  # not split again below
            chord = points[b] - points[a]
            w = np.clip((chain_points - points[a]) @ chord / (chord @ chord), 0.0, 1.0)
            split_edge(e, chain_points, w)
    tree = cKDTree(points) if project is not None else None
    for e in np.flatnonzero(pieces > 1):
        a, b = new_boundary[e]
        fractions = graded_split(pieces[e], h_start[e], h_end[e])
        candidates = (1.0 - fractions)[:, None] * points[a] + fractions[:, None] * points[b]
        if project is not None:
            candidates = project(candidates)
            if not _clean_wrap(points, a, b, candidates, tree):
                continue
        elif forbidden is not None and np.any(forbidden(candidates)):
            continue
        split_edge(e, candidates, fractions)
    if split_edges:
        work.boundary = np.vstack([new_boundary, np.array(split_edges, dtype=np.int64)])
        work.boundary_tags = np.concatenate([new_tags, np.array(split_tags, dtype=new_tags.dtype)])


def insert_in_yielded_cells(work: _Work, indicator: np.ndarray, forbidden=None) -> np.ndarray:
    """A particle at the centroid of each yielding cell; returns the (m,) cells changed.

    Cells with the indicator above ``refine_threshold``, larger than ``insert_size_factor``
    ``min_size``, largest indicator first, none inside a body (``forbidden``).  The cells
    changed are those with a removed particle and these.
    """
    points, cells, s = work.points, work.cells, work.settings
    touched = np.any(work.removed[cells], axis=1)
    if s.min_size <= 0:
        return touched
    sizes = cell_sizes(points, cells)
    chosen = np.flatnonzero((indicator > s.refine_threshold)
                            & (sizes > s.insert_size_factor * s.min_size) & ~touched)  # fmt: skip
    chosen = chosen[np.argsort(-indicator[chosen], kind="stable")]
    if forbidden is not None and chosen.size:
        chosen = chosen[~forbidden(points[cells[chosen]].mean(axis=1))]
    for c in chosen:
        if work.insert(points[cells[c]].mean(axis=0), list(cells[c]), [1.0 / 3.0] * 3) is None:
            break
        touched[c] = True
        work.inserted_interior += 1
    return touched


def fan_cells(cells, n, chord_chains, touched, split_sides) -> dict:
    """The old cells that can be split exactly: cell -> its split side's chain.

    A cell whose one change is a boundary side split at points on the side's chord is
    replaced by the fan of triangles from its opposite vertex to the pieces of that side.
    The P1 displacement and the cell's constant strain are then those of the old mesh
    (the new particles interpolate the side linearly), so the children keep their parent's
    Gauss-point state exactly and the discrete equilibrium is unchanged; a re-triangulation
    maps the state instead, which loses accuracy where it varies steeply (a cavity's bore).
    Excluded: cells touched otherwise (``touched``: a removed vertex, a centroid insertion,
    a particle touching a body, whose nodal contact force at the new particle is not its
    parent's) and cells with two split sides.  Used with ``remeshing.fan_splits``.
    """
    if not chord_chains:
        return {}
    sides = np.array([(c[0], c[-1]) for c in chord_chains], dtype=np.int64)
    side_cell, _ = directed_side_lookup(cells, sides, n)
    all_cells, _ = directed_side_lookup(cells, np.array(split_sides, dtype=np.int64), n)
    splits_per_cell = np.bincount(all_cells[all_cells >= 0], minlength=cells.shape[0])
    return {int(c): np.array(chain, dtype=np.int64)
            for c, chain in zip(side_cell, chord_chains)
            if c >= 0 and not touched[c] and splits_per_cell[c] == 1}  # fmt: skip


def adapt(points, cells, boundary, boundary_tags, target, indicator, in_contact,
          settings: AdaptSettings, forbidden=None, project=None,
          deep=None, wrap=None) -> Adaptation:  # fmt: skip
    """Decide the removals and insertions for one remesh: the passes in their order.

    Args:
        points: (n, 2) particle positions.
        cells: (m, 3) counter-clockwise triangles.
        boundary: (k, 2) oriented boundary edges.
        boundary_tags: (k,) their tags.
        target: (n,) target size h_t of each particle.
        indicator: (m,) plastic indicator of each cell (refinement where > threshold).
        in_contact: (n,) bool, particles in contact with a rigid body.
        settings: the thresholds.
        forbidden: optional ``points (k, 2) -> bool (k,)``, True where no particle may be
            inserted (inside a rigid body: a chord across a footing corner).
        project: optional ``points (k, 2) -> points (k, 2)`` moving points out of the rigid
            bodies onto their surface: boundary edges are then split even where their chord
            crosses a body, the new particles lying on the body (the soil wraps the tool
            instead of bridging across it).
        deep: optional (n,) bool, particles driven deep into a rigid body (far beyond the
            penetration the penalty leaves): they are removed, a boundary one by merging its
            two edges (the merged edge, across the body, is then split onto its surface when
            ``project`` is given).  Their penalty force would otherwise stall Newton.
        wrap: optional ``(starts (k, 2), ends (k, 2)) -> [(i, path, protrusion), ...]``, the
            bodies' outlines that boundary chords cut off on the soil side
            (``particles.bodies.Bodies.wrap_paths``).
    """
    n = points.shape[0]
    work = _Work(points, cells, boundary, boundary_tags, target, in_contact, settings)
    deep = np.zeros(n, dtype=bool) if deep is None else np.asarray(deep, dtype=bool)
    contact_targets(work)
    remove_crowded(work)
    remove_near_boundary(work)
    sliver_boundary = remove_sliver_vertices(work)
    remove_deep_interior(work, deep)
    merge_boundary(work, sliver_boundary, deep)
    work.set_budget()
    split_boundary(work, forbidden, project, wrap)
    touched = insert_in_yielded_cells(work, indicator, forbidden)
    fans = fan_cells(cells, n, work.chord_chains, touched | np.any(in_contact[cells], axis=1),
                     work.split_sides)  # fmt: skip
    if work.split_sides:  # the old cells on a split boundary edge (merged edges: removed node)
        side_cell, _ = directed_side_lookup(cells, np.array(work.split_sides, dtype=np.int64), n)
        touched[side_cell[side_cell >= 0]] = True
    n_new = len(work.new_points)
    return Adaptation(
        keep=~work.removed,
        new_points=np.array(work.new_points, dtype=float).reshape(n_new, 2),
        interpolation=csr_matrix((work.weights, (work.rows, work.cols)), shape=(n_new, n)),
        boundary=work.boundary,
        boundary_tags=work.boundary_tags,
        touched=touched,
        fans=fans,
        removed_interior=int(work.removed.sum()) - work.removed_boundary,
        removed_boundary=work.removed_boundary,
        inserted_interior=work.inserted_interior,
        inserted_boundary=work.inserted_boundary,
    )
