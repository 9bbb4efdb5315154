"""Quarter annulus a0 <= r <= b0 in the first quadrant, meshed by gmsh, sides tagged by name."""

from __future__ import annotations

from gpfem_fenicsx.compat import MPI, dolfinx

import numpy as np

from .gmsh_bridge import gmsh_model_to_mesh

_SIDES = ("inner", "outer", "bottom", "left")


def annulus_mesh(geometry, mesh_spec, comm=MPI.COMM_WORLD):
    """P1 triangles, tagged sides: ``size_near`` near the inner arc, graded to ``size``.

    ``size_near`` within ``near_radius`` (default (b0 - a0) / 4) of the arc, graded to
    ``size`` over a further ``near_radius``.
    """
    a0, b0 = geometry.inner_radius, geometry.outer_radius

    def build(gmsh):
        occ = gmsh.model.occ
        centre = occ.addPoint(0.0, 0.0, 0.0)
        p = [occ.addPoint(x, y, 0.0) for x, y in ((a0, 0.0), (b0, 0.0), (0.0, b0), (0.0, a0))]
        bottom = occ.addLine(p[0], p[1])
        outer = occ.addCircleArc(p[1], centre, p[2])
        left = occ.addLine(p[2], p[3])
        inner = occ.addCircleArc(p[3], centre, p[0])
        occ.addPlaneSurface([occ.addCurveLoop([bottom, outer, left, inner])])
        occ.synchronize()
        gmsh.model.addPhysicalGroup(2, [1], 1)
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        if mesh_spec.size_near > 0:
            field = gmsh.model.mesh.field
            distance = field.add("Distance")
            field.setNumbers(distance, "CurvesList", [inner])
            field.setNumber(distance, "Sampling", 200)
            threshold = field.add("Threshold")
            field.setNumber(threshold, "InField", distance)
            field.setNumber(threshold, "SizeMin", mesh_spec.size_near)
            field.setNumber(threshold, "SizeMax", mesh_spec.size)
            near = mesh_spec.near_radius or 0.25 * (b0 - a0)
            field.setNumber(threshold, "DistMin", near)
            field.setNumber(threshold, "DistMax", 2.0 * near)
            field.setAsBackgroundMesh(threshold)
            gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
            gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
            gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        else:
            gmsh.option.setNumber("Mesh.MeshSizeMin", mesh_spec.size)
            gmsh.option.setNumber("Mesh.MeshSizeMax", mesh_spec.size)

    msh = gmsh_model_to_mesh(build, comm)
    tol = 1e-8 * b0
    markers = {
        "inner": lambda x: np.abs(np.hypot(x[0], x[1]) - a0) < tol,
        "outer": lambda x: np.abs(np.hypot(x[0], x[1]) - b0) < tol,
        "bottom": lambda x: np.abs(x[1]) < tol,
        "left": lambda x: np.abs(x[0]) < tol,
    }
    fdim = msh.topology.dim - 1
    msh.topology.create_connectivity(fdim, msh.topology.dim)
    ids = {side: i for i, side in enumerate(_SIDES, start=1)}
    facets, values = [], []
    for side in _SIDES:
        found = dolfinx.mesh.locate_entities_boundary(msh, fdim, markers[side])
        facets.append(found)
        values.append(np.full(found.size, ids[side], dtype=np.int32))
    facets, first = np.unique(np.concatenate(facets), return_index=True)
    tags = dolfinx.mesh.meshtags(msh, fdim, facets.astype(np.int32), np.concatenate(values)[first])
    return msh, tags, ids
