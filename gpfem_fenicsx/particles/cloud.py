"""The node cloud on rank 0, and the way between it and a distributed dolfinx mesh.

:func:`gather_cloud` collects the owned nodes and cells of every rank on rank 0 in a
rank-independent order (the order they were given to ``create_mesh``, recovered from
``geometry.input_global_indices`` and ``topology.original_cell_index``), so that every remesh
decision made from it is the same serially and in parallel.  :func:`distribute_cloud` builds
the new mesh with ``dolfinx.mesh.create_mesh`` from rank 0's arrays and hands each rank its
nodal and cell values by the same two index maps: nodal fields follow the particles with no
search.
"""

from __future__ import annotations

from dataclasses import dataclass

from gpfem_fenicsx.compat import dolfinx  # noqa: F401  (import guard first)

import basix.ufl
import numpy as np
import ufl
from dolfinx import mesh as dmesh
from dolfinx.graph import adjacencylist
from dolfinx.io.utils import distribute_entity_data

from .geometry import boundary_edges, orient_counter_clockwise
from .state import ParticleState


@dataclass
class NodeCloud:
    """Particles, their triangulation and their data, on rank 0.

    Attributes:
        points: (n, 2) particle positions.
        cells: (m, 3) counter-clockwise triangles.
        boundary: (k, 2) boundary edges, oriented with the domain on the left.
        boundary_tags: (k,) facet tag of each boundary edge (0: untagged).
        state: the particles' and Gauss points' values (None: geometry only).
    """

    points: np.ndarray
    cells: np.ndarray
    boundary: np.ndarray
    boundary_tags: np.ndarray
    state: ParticleState | None = None
    #: sorted input indices of the particles of a gathered cloud (``scatter_to_nodes``)
    node_ids: np.ndarray | None = None

    @property
    def num_points(self) -> int:
        """Number of particles."""
        return self.points.shape[0]

    @property
    def num_cells(self) -> int:
        """Number of triangles."""
        return self.cells.shape[0]


def _owned_nodes(msh) -> int:
    return msh.geometry.index_map().size_local


def _owned_cells(msh) -> int:
    return msh.topology.index_map(msh.topology.dim).size_local


def gather_cloud(msh, facet_tags, state: ParticleState | None = None) -> NodeCloud | None:
    """Collect the mesh, its facet tags and the given state on rank 0 (None elsewhere).

    Args:
        msh: the current (distributed) mesh.
        facet_tags: its boundary facet tags.
        state: values per local geometry node and local cell (owned first, as geometry.x
            and the topology), or None.
    """
    comm = msh.comm
    owned_n, owned_c = _owned_nodes(msh), _owned_cells(msh)
    inputs = np.asarray(msh.geometry.input_global_indices, dtype=np.int64)
    cells_local = msh.geometry.dofmaps[0][:owned_c]
    fdim = msh.topology.dim - 1
    msh.topology.create_connectivity(fdim, msh.topology.dim)
    facets = dmesh.exterior_facet_indices(msh.topology)
    facet_nodes = dmesh.entities_to_geometry(msh, fdim, facets)
    tag_of = np.zeros(facets.size, dtype=np.int32)
    if facet_tags is not None and facet_tags.indices.size:
        pos = np.searchsorted(facet_tags.indices, facets)
        pos = np.clip(pos, 0, facet_tags.indices.size - 1)
        hit = facet_tags.indices[pos] == facets
        tag_of[hit] = facet_tags.values[pos[hit]]
    local = {
        "node_ids": inputs[:owned_n],
        "x": msh.geometry.x[:owned_n, :2].copy(),
        "cell_ids": np.asarray(msh.topology.original_cell_index[:owned_c], dtype=np.int64),
        "cells": inputs[cells_local],
        "facets": inputs[facet_nodes],
        "facet_tags": tag_of,
        "state": None if state is None else state.map_nodes(lambda v: v[:owned_n]).map_cells(
            lambda v: v[:owned_c]),
    }
    parts = comm.gather(local, root=0)
    if comm.rank != 0:
        return None
    node_ids = np.concatenate([p["node_ids"] for p in parts])
    order = np.argsort(node_ids, kind="stable")
    sorted_ids = node_ids[order]
    points = np.concatenate([p["x"] for p in parts])[order]
    cell_ids = np.concatenate([p["cell_ids"] for p in parts])
    corder = np.argsort(cell_ids, kind="stable")
    cells = np.searchsorted(sorted_ids, np.concatenate([p["cells"] for p in parts]))[corder]
    cells = orient_counter_clockwise(points, cells)
    boundary = boundary_edges(cells)
    # tags of the gathered facets, matched to the oriented boundary edges
    fac = np.searchsorted(sorted_ids, np.concatenate([p["facets"] for p in parts]))
    ftag = np.concatenate([p["facet_tags"] for p in parts])
    n = points.shape[0]
    fkeys = np.minimum(fac[:, 0], fac[:, 1]) * n + np.maximum(fac[:, 0], fac[:, 1])
    forder = np.argsort(fkeys)
    bkeys = np.minimum(boundary[:, 0], boundary[:, 1]) * n + np.maximum(
        boundary[:, 0], boundary[:, 1]
    )
    pos = np.clip(np.searchsorted(fkeys[forder], bkeys), 0, max(fkeys.size - 1, 0))
    tags = np.where(fkeys[forder][pos] == bkeys, ftag[forder][pos], 0).astype(np.int32)
    gathered = None
    if state is not None:
        gathered = ParticleState.concatenate([p["state"] for p in parts], order, corder)
    return NodeCloud(points, cells, boundary, tags, gathered, sorted_ids)


def scatter_to_nodes(msh, cloud: NodeCloud | None, values: np.ndarray | None) -> np.ndarray:
    """Per-particle ``values`` of rank 0's gathered cloud, in each rank's local node order."""
    ids, values = msh.comm.bcast((cloud.node_ids, values) if msh.comm.rank == 0 else None, 0)
    local = np.asarray(msh.geometry.input_global_indices, dtype=np.int64)
    return values[np.searchsorted(ids, local)]


def distribute_cloud(cloud: NodeCloud | None, comm, coordinate_element=None):
    """Build the distributed mesh of rank 0's cloud.

    ``coordinate_element``: that of the mesh being replaced, so that the run's compiled forms
    fit the new mesh (P1 Lagrange if None).  Returns (mesh, facet_tags, state) with the
    cloud's state in each rank's local geometry-node and cell order (owned and ghost).
    """
    if coordinate_element is None:
        coordinate_element = basix.ufl.element("Lagrange", "triangle", 1, shape=(2,))
    cmap = ufl.Mesh(coordinate_element)
    root = comm.rank == 0
    cells = cloud.cells if root else np.empty((0, 3), dtype=np.int64)
    x = cloud.points if root else np.empty((0, 2), dtype=np.float64)
    msh = dmesh.create_mesh(comm, np.ascontiguousarray(cells, dtype=np.int64), cmap,
                            np.ascontiguousarray(x, dtype=np.float64))  # fmt: skip
    fdim = msh.topology.dim - 1
    msh.topology.create_connectivity(fdim, msh.topology.dim)
    edges = cloud.boundary if root else np.empty((0, 2), dtype=np.int64)
    values = cloud.boundary_tags if root else np.empty(0, dtype=np.int32)
    entities, tag_values = distribute_entity_data(
        msh, fdim, np.ascontiguousarray(edges, dtype=np.int64),
        np.ascontiguousarray(values, dtype=np.int32),
    )  # fmt: skip
    tags = dmesh.meshtags_from_entities(
        msh, fdim, adjacencylist(entities), np.asarray(tag_values, dtype=np.int32)
    )
    state = comm.bcast(cloud.state if root else None, root=0)
    node_ids = np.asarray(msh.geometry.input_global_indices, dtype=np.int64)
    cell_ids = np.asarray(msh.topology.original_cell_index, dtype=np.int64)
    if state is not None:
        state = state.map_nodes(lambda v: v[node_ids]).map_cells(lambda v: v[cell_ids])
    return msh, tags, state
