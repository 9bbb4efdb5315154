"""Rectangle [x0, x0 + width] x [y0, y0 + height], structured (dolfinx) or gmsh."""

from __future__ import annotations

import math

from gpfem_fenicsx.compat import MPI, dolfinx

import numpy as np

from .gmsh_bridge import gmsh_model_to_mesh


def _tag_sides(msh, geometry) -> tuple:
    x0, y0 = geometry.x0, geometry.y0
    x1, y1 = x0 + geometry.width, y0 + geometry.height
    tol = 1e-9 * max(geometry.width, geometry.height)
    xf = x0 + geometry.footing_width
    markers = {
        "left": lambda x: np.isclose(x[0], x0, atol=tol),
        "right": lambda x: np.isclose(x[0], x1, atol=tol),
        "bottom": lambda x: np.isclose(x[1], y0, atol=tol),
        "footing": lambda x: np.isclose(x[1], y1, atol=tol) & (x[0] <= xf + tol),
        "top": lambda x: np.isclose(x[1], y1, atol=tol),
    }
    names = geometry.boundaries
    order = [n for n in ("footing", "left", "right", "bottom", "top") if n in names]
    fdim = msh.topology.dim - 1
    msh.topology.create_connectivity(fdim, msh.topology.dim)
    ids = {side: i for i, side in enumerate(names, start=1)}
    facets, values = [], []
    for side in order:  # the footing before the rest of the top
        found = dolfinx.mesh.locate_entities_boundary(msh, fdim, markers[side])
        facets.append(found)
        values.append(np.full(found.size, ids[side], dtype=np.int32))
    facets = np.concatenate(facets)
    values = np.concatenate(values)
    # a corner facet cannot belong to two sides; keep the first tag of duplicates
    facets, first = np.unique(facets, return_index=True)
    tags = dolfinx.mesh.meshtags(msh, fdim, facets.astype(np.int32), values[first])
    return tags, ids


def rectangle_mesh(geometry, mesh_spec, comm=MPI.COMM_WORLD):
    """Triangulate the rectangle with P1 triangles of size about ``mesh_spec.size``."""
    nx = max(1, math.ceil(geometry.width / mesh_spec.size - 1e-9))
    ny = max(1, math.ceil(geometry.height / mesh_spec.size - 1e-9))
    if mesh_spec.generator == "structured":
        diagonal = {
            "right": dolfinx.mesh.DiagonalType.right,
            "left": dolfinx.mesh.DiagonalType.left,
            "crossed": dolfinx.mesh.DiagonalType.crossed,
        }[mesh_spec.diagonal]
        corners = [
            np.array([geometry.x0, geometry.y0]),
            np.array([geometry.x0 + geometry.width, geometry.y0 + geometry.height]),
        ]
        msh = dolfinx.mesh.create_rectangle(
            comm, corners, [nx, ny], dolfinx.mesh.CellType.triangle, diagonal=diagonal
        )
    else:
        msh = gmsh_model_to_mesh(_gmsh_rectangle(geometry, mesh_spec), comm)
    tags, ids = _tag_sides(msh, geometry)
    return msh, tags, ids


def _gmsh_rectangle(geometry, mesh_spec):
    """Rectangle (with a point at the footing edge); graded towards it if size_near > 0."""
    size = mesh_spec.size

    def build(gmsh):
        occ = gmsh.model.occ
        x0, y0, w, h = geometry.x0, geometry.y0, geometry.width, geometry.height
        corners = [(x0, y0), (x0 + w, y0), (x0 + w, y0 + h)]
        if geometry.footing_width > 0:
            corners.append((x0 + geometry.footing_width, y0 + h))
        corners.append((x0, y0 + h))
        points = [occ.addPoint(x, y, 0.0) for x, y in corners]
        lines = [occ.addLine(points[i], points[(i + 1) % len(points)]) for i in range(len(points))]
        occ.addPlaneSurface([occ.addCurveLoop(lines)])
        occ.synchronize()
        gmsh.model.addPhysicalGroup(2, [1], 1)
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        fields = []
        field = gmsh.model.mesh.field
        if mesh_spec.size_near > 0:
            edge = points[3]
            radius = mesh_spec.near_radius or geometry.footing_width
            distance = field.add("Distance")
            field.setNumbers(distance, "PointsList", [edge])
            threshold = field.add("Threshold")
            field.setNumber(threshold, "InField", distance)
            field.setNumber(threshold, "SizeMin", mesh_spec.size_near)
            field.setNumber(threshold, "SizeMax", size)
            field.setNumber(threshold, "DistMin", radius)
            field.setNumber(threshold, "DistMax", 4.0 * radius)
            fields.append(threshold)
        for spec in mesh_spec.refine_boxes:  # size inside, linear grading over `grading`
            box = field.add("Box")
            for key, value in (("VIn", spec.size), ("VOut", size), ("XMin", spec.x0),
                               ("XMax", spec.x1), ("YMin", spec.y0), ("YMax", spec.y1),
                               ("Thickness", spec.grading)):  # fmt: skip
                field.setNumber(box, key, value)
            fields.append(box)
        if fields:
            if len(fields) > 1:
                smallest = field.add("Min")
                field.setNumbers(smallest, "FieldsList", fields)
                fields = [smallest]
            field.setAsBackgroundMesh(fields[0])
            gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
            gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
            gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        else:
            gmsh.option.setNumber("Mesh.MeshSizeMin", size)
            gmsh.option.setNumber("Mesh.MeshSizeMax", size)

    return build
