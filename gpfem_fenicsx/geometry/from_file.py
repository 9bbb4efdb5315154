"""Domains from files and from gmsh OCC models: read on rank 0 by meshio, distributed by dolfinx.

Every path goes through one reader (:func:`read_triangulation`): a gmsh ``.geo`` file or an
OCC model built here (:func:`polygon_mesh`, :func:`disk_mesh`) is meshed by gmsh and written
as ``.msh``; that, or any other file meshio reads (``.msh``, ``.vtu``, ``.xdmf``, ...),
gives the P1 triangles and the tagged boundary lines.  Boundary names are the physical curve
names (gmsh) or, in a file without names, the tag numbers as text.  The particles, triangles
and tagged boundary edges then become a dolfinx mesh with its facet tags as a remeshed cloud does
(``particles.cloud.distribute_cloud``).
"""

from __future__ import annotations

import contextlib
import io
import math
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np

from gpfem_fenicsx.case.errors import CaseError

from .gmsh_bridge import gmsh_session


def _triangles_and_lines(mesh, source: str):
    """(points (n, 2), triangles, boundary lines, their tags, name -> tag) of a meshio mesh."""
    triangles = [block.data for block in mesh.cells if block.type == "triangle"]
    if not triangles:
        kinds = ", ".join(sorted({block.type for block in mesh.cells})) or "none"
        raise CaseError("geometry.path", f"{source} has no P1 triangles (cells: {kinds})")
    triangles = np.vstack(triangles).astype(np.int64)
    lines, tags = [], []
    physical = mesh.cell_data.get("gmsh:physical") or next(
        (v for k, v in mesh.cell_data.items() if k in ("cell_tags", "medit:ref", "tags")), None)
    for k, block in enumerate(mesh.cells):
        if block.type == "line" and physical is not None:
            lines.append(block.data)
            tags.append(np.asarray(physical[k], dtype=np.int64))
    lines = np.vstack(lines).astype(np.int64) if lines else np.zeros((0, 2), np.int64)
    tags = np.concatenate(tags) if tags else np.zeros(0, np.int64)
    names = {name: int(tag) for name, (tag, dim) in
             ((n, v[:2]) for n, v in mesh.field_data.items()) if int(dim) == 1}  # fmt: skip
    for tag in np.unique(tags):  # tags without a name are named by their number
        if int(tag) not in names.values():
            names[str(int(tag))] = int(tag)
    used = np.unique(triangles)
    renumber = np.full(mesh.points.shape[0], -1, dtype=np.int64)
    renumber[used] = np.arange(used.size)
    keep = np.all(renumber[lines] >= 0, axis=1) if lines.size else np.zeros(0, bool)
    return (mesh.points[used, :2].astype(float), renumber[triangles], renumber[lines[keep]],
            tags[keep], names)  # fmt: skip


def _mesh_geo(path: Path):
    """A ``.geo`` file meshed by gmsh (2D, P1), read back through meshio."""
    import meshio

    with gmsh_session() as gmsh:
        try:
            try:
                gmsh.open(str(path))
            except Exception as err:  # gmsh raises a bare Exception with its message
                raise CaseError("geometry.path", f"gmsh cannot read {path}: {err}") from None
            return _write_and_read(gmsh, meshio)
        finally:
            gmsh.clear()


def _write_and_read(gmsh, meshio):
    """Mesh the current gmsh model in 2D and read it with meshio (a temporary .msh)."""
    gmsh.model.mesh.generate(2)
    gmsh.option.setNumber("Mesh.SaveAll", 0)
    with tempfile.TemporaryDirectory() as folder:
        target = Path(folder) / "domain.msh"
        gmsh.write(str(target))
        return meshio.read(target)


def read_triangulation(path: Path):
    """(points, triangles, boundary lines, their tags, boundary name -> tag) of a file."""
    import meshio

    path = Path(path)
    if not path.is_file():
        raise CaseError("geometry.path", f"{path} does not exist")
    if path.suffix == ".geo":
        mesh = _mesh_geo(path)
    else:
        quiet = io.StringIO()
        try:  # meshio prints and may even exit on a file it cannot parse
            with contextlib.redirect_stdout(quiet), contextlib.redirect_stderr(quiet):
                mesh = meshio.read(path)
        except (Exception, SystemExit) as err:
            reason = str(err) if not isinstance(err, SystemExit) else quiet.getvalue().strip()
            reason = (reason.splitlines() or ["unknown format"])[-1]
            raise CaseError("geometry.path", f"meshio cannot read {path}: {reason}") from None
    return _triangles_and_lines(mesh, str(path))


@lru_cache(maxsize=16)
def _bounds(path: str, mtime: float) -> tuple[float, float, float, float, float]:
    from gpfem_fenicsx.particles.geometry import signed_areas

    points, triangles = read_triangulation(Path(path))[:2]
    area = float(np.abs(signed_areas(points, triangles)).sum())
    return (float(points[:, 0].min()), float(points[:, 0].max()),
            float(points[:, 1].min()), float(points[:, 1].max()), area)  # fmt: skip


def file_bounds(path: str) -> tuple[float, float, float, float, float]:
    """(x_min, x_max, y_min, y_max, area) of a file's domain (m, m^2; read once per version)."""
    target = Path(path)
    if not target.is_file():
        raise CaseError("geometry.path", f"{path} does not exist")
    return _bounds(str(target.resolve()), target.stat().st_mtime)


def _distribute(triangulation, declared, comm, source: str):
    """The dolfinx mesh, facet tags and boundary ids of rank 0's triangulation."""
    from gpfem_fenicsx.particles.cloud import NodeCloud, distribute_cloud
    from gpfem_fenicsx.particles.geometry import boundary_edges, orient_counter_clockwise

    cloud, names, error = None, None, None
    if comm.rank == 0:
        try:
            points, triangles, lines, tags, names = triangulation()
        except CaseError as err:
            error = (err.key, err.reason)
        missing = [name for name in declared if error is None and name not in names]
        if missing:
            known = ", ".join(names) or "none"
            error = ("geometry.boundaries", f"{source} has no boundary {missing[0]!r} (its "
                     f"named boundaries: {known})")  # fmt: skip
        if error is None:
            triangles = orient_counter_clockwise(points, triangles)
            boundary = boundary_edges(triangles)
            n = points.shape[0]
            keys = np.minimum(lines[:, 0], lines[:, 1]) * n + np.maximum(lines[:, 0], lines[:, 1])
            tag_of = dict(zip(keys.tolist(), tags.tolist()))
            edge_keys = (np.minimum(boundary[:, 0], boundary[:, 1]) * n
                         + np.maximum(boundary[:, 0], boundary[:, 1]))  # fmt: skip
            boundary_tags = np.array([tag_of.get(k, 0) for k in edge_keys.tolist()], np.int32)
            cloud = NodeCloud(points, triangles, boundary, boundary_tags)
    names, error = comm.bcast((names, error), root=0)
    if error is not None:  # on every rank (a CaseError does not pickle)
        raise CaseError(*error)
    msh, tags, _ = distribute_cloud(cloud, comm)
    return msh, tags, {name: names[name] for name in declared}


def file_mesh(geometry, mesh_spec, comm):
    """The mesh of a ``MeshFile`` geometry (``mesh_spec`` is not used: the file's sizes)."""
    path = Path(geometry.path)
    return _distribute(lambda: read_triangulation(path), geometry.boundaries, comm, str(path))


def polygon_mesh(geometry, mesh_spec, comm):
    """A ``Polygon`` geometry through gmsh OCC: its sides and circular holes named."""
    return _occ_mesh("polygon", _polygon_model, geometry, mesh_spec, comm)


def disk_mesh(geometry, mesh_spec, comm):
    """A ``Disk`` geometry (a circular sector or the whole disk) through gmsh OCC."""
    return _occ_mesh("disk", _disk_model, geometry, mesh_spec, comm)


def _occ_mesh(name: str, model, geometry, mesh_spec, comm):
    """Mesh the OCC model ``model(occ, geometry)`` on rank 0 and distribute it.

    ``model`` adds the geometry and returns (surface, curves of each boundary name, curves
    the ``size_near`` grading is measured from, its default ``near_radius``).  The mesh is
    ``mesh.size``, graded to ``mesh.size_near`` within ``near_radius`` of those curves.
    """
    import meshio

    def build():
        with gmsh_session() as gmsh:
            try:
                gmsh.model.add(name)
                surface, groups, graded, default_near = model(gmsh.model.occ, geometry)
                gmsh.model.occ.synchronize()
                gmsh.model.addPhysicalGroup(2, [surface], 1)
                for tag, boundary in enumerate(geometry.boundaries, start=1):
                    group = gmsh.model.addPhysicalGroup(1, groups[boundary], tag)
                    gmsh.model.setPhysicalName(1, group, boundary)
                gmsh.option.setNumber("Mesh.MeshSizeMax", mesh_spec.size)
                if mesh_spec.size_near > 0:
                    _grade(gmsh, graded, mesh_spec, mesh_spec.near_radius or default_near)
                return _triangles_and_lines(_write_and_read(gmsh, meshio), f"the {name}")
            finally:
                gmsh.clear()

    return _distribute(build, geometry.boundaries, comm, f"the {name}")


def _grade(gmsh, curves, mesh_spec, near: float) -> None:
    """``size_near`` within ``near`` of ``curves``, growing to ``size`` at twice that."""
    field = gmsh.model.mesh.field
    distance = field.add("Distance")
    field.setNumbers(distance, "CurvesList", curves)
    threshold = field.add("Threshold")
    field.setNumber(threshold, "InField", distance)
    field.setNumber(threshold, "SizeMin", mesh_spec.size_near)
    field.setNumber(threshold, "SizeMax", mesh_spec.size)
    field.setNumber(threshold, "DistMin", near)
    field.setNumber(threshold, "DistMax", 2.0 * near)
    field.setAsBackgroundMesh(threshold)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)


def _polygon_model(occ, geometry):
    """A ``Polygon``'s outline and holes (``_occ_mesh``); graded from the holes, or the sides."""
    xy = np.reshape(geometry.vertices, (-1, 2))
    points = [occ.addPoint(x, y, 0.0) for x, y in xy]
    sides = [occ.addLine(points[k], points[(k + 1) % len(points)])
             for k in range(len(points))]  # fmt: skip
    loops = [occ.addCurveLoop(sides)]
    holes = []
    for x, y, r in np.reshape(geometry.holes, (-1, 3)):
        holes.append(occ.addCircle(x, y, 0.0, r))
        loops.append(occ.addCurveLoop([holes[-1]]))
    surface = occ.addPlaneSurface(loops)
    groups = {name: [curve] for name, curve in zip(geometry.boundaries, sides + holes)}
    return surface, groups, holes or sides, 0.1 * math.hypot(*np.ptp(xy, axis=0))


def _disk_model(occ, geometry):
    """A ``Disk``'s arc and, for a sector, its two rays (``_occ_mesh``); graded from the arc.

    The arc is drawn in pieces of at most 120 degrees (gmsh's arcs are below 180).
    """
    R, angle = geometry.radius, geometry.angle
    pieces = math.ceil(angle / 120.0)
    phis = np.radians(np.linspace(0.0, angle, pieces + 1))
    whole = angle == 360.0
    centre = occ.addPoint(0.0, 0.0, 0.0)
    rim = [occ.addPoint(R * math.cos(p), R * math.sin(p), 0.0) for p in phis[: pieces]]
    rim.append(rim[0] if whole else occ.addPoint(R * math.cos(phis[-1]),
                                                 R * math.sin(phis[-1]), 0.0))  # fmt: skip
    arcs = [occ.addCircleArc(rim[k], centre, rim[k + 1]) for k in range(pieces)]
    groups = {"arc": arcs}
    if whole:
        loop = arcs
    else:
        groups["start"] = [occ.addLine(centre, rim[0])]
        groups["end"] = [occ.addLine(rim[-1], centre)]
        loop = [*groups["start"], *arcs, *groups["end"]]
    surface = occ.addPlaneSurface([occ.addCurveLoop(loop)])
    if whole:  # the centre only placed the arcs
        occ.synchronize()
        occ.remove([(0, centre)])
    return surface, groups, arcs, 0.25 * R
