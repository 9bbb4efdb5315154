"""Parametric meshes per geometry family, returned with named facet tags."""

from __future__ import annotations

from dataclasses import dataclass

from gpfem_fenicsx.compat import MPI, dolfinx

from .annulus import annulus_mesh
from .from_file import disk_mesh, file_mesh, polygon_mesh
from .quadrilateral import quadrilateral_mesh
from .rectangle import rectangle_mesh


@dataclass
class TaggedMesh:
    """A dolfinx mesh with its boundary facets tagged by name."""

    mesh: dolfinx.mesh.Mesh
    facet_tags: dolfinx.mesh.MeshTags
    boundary_ids: dict[str, int]


_BUILDERS = {
    "rectangle": rectangle_mesh,
    "quadrilateral": quadrilateral_mesh,
    "annulus": annulus_mesh,
    "disk": disk_mesh,
    "polygon": polygon_mesh,
    "file": file_mesh,
}


def build_mesh(geometry, mesh_spec, comm=MPI.COMM_WORLD) -> TaggedMesh:
    """Mesh ``geometry`` (a schema geometry dataclass) as ``mesh_spec`` asks."""
    msh, tags, ids = _BUILDERS[geometry.family](geometry, mesh_spec, comm)
    return TaggedMesh(msh, tags, ids)
