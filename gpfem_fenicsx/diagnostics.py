"""Mesh-level diagnostics of a solution (no physics): the pressure oscillation indicator."""

from __future__ import annotations

from gpfem_fenicsx.compat import MPI

import numpy as np

from gpfem_fenicsx.particles.geometry import minimum_angles, shape_quality


def cell_jump_indicator(mesh, values: np.ndarray) -> float:
    """Oscillation of a cell field: RMS jump across interior facets over its RMS variation.

        eta = sqrt(mean_F (v_L - v_R)^2) / sqrt(mean_K (v - mean v)^2)

    over the owned interior facets F and owned cells K.  A smooth field sampled on cells of
    size h gives eta ~ h / L (jumps ~ h |grad v|, variation ~ L |grad v|) and falls under
    refinement; a checkerboard gives eta ~ 2 on any mesh.  ``values`` holds one value per
    local cell (owned and ghost).  0 for a constant field, and for one whose variation is at
    round-off (below 1e-9 of its magnitude, as in a homogeneous test), where the ratio would
    be noise over noise.
    """
    tdim = mesh.topology.dim
    mesh.topology.create_connectivity(tdim - 1, tdim)
    f2c = mesh.topology.connectivity(tdim - 1, tdim)
    nfacets = mesh.topology.index_map(tdim - 1).size_local
    offsets = f2c.offsets[: nfacets + 1]
    counts = np.diff(offsets)
    interior = np.flatnonzero(counts == 2)
    first = f2c.array[offsets[interior]]
    second = f2c.array[offsets[interior] + 1]
    jumps = values[first] - values[second]
    ncells = mesh.topology.index_map(tdim).size_local
    owned = values[:ncells]
    comm = mesh.comm
    total = comm.allreduce(float(owned.sum()), op=MPI.SUM)
    count = comm.allreduce(int(ncells), op=MPI.SUM)
    mean = total / max(count, 1)
    variation = comm.allreduce(float(((owned - mean) ** 2).sum()), op=MPI.SUM) / max(count, 1)
    nf = comm.allreduce(int(interior.size), op=MPI.SUM)
    jump = comm.allreduce(float((jumps**2).sum()), op=MPI.SUM) / max(nf, 1)
    magnitude = comm.allreduce(float((owned**2).sum()), op=MPI.SUM) / max(count, 1)
    if variation <= 1e-18 * magnitude or variation <= 0.0:
        return 0.0
    return float(np.sqrt(jump / variation))


def _owned_triangles(mesh):
    x = mesh.geometry.x[:, :2]
    ncells = mesh.topology.index_map(mesh.topology.dim).size_local
    return x, mesh.geometry.dofmaps[0][:ncells]


def minimum_angle(mesh) -> float:
    """Smallest interior angle (degrees) of all triangles, over all ranks."""
    x, cells = _owned_triangles(mesh)
    smallest = float(minimum_angles(x, cells).min()) if cells.shape[0] else 180.0
    return mesh.comm.allreduce(smallest, op=MPI.MIN)


def minimum_shape_quality(mesh) -> float:
    """Smallest shape quality 4 sqrt(3) A / sum(l^2) of all triangles (1 equilateral, 0 flat).

    The P1 analogue of a Jacobian ratio: the cell Jacobian's determinant against the one of
    the equilateral triangle with the same edge lengths squared.
    """
    x, cells = _owned_triangles(mesh)
    smallest = float(shape_quality(x, cells).min()) if cells.shape[0] else 1.0
    return mesh.comm.allreduce(smallest, op=MPI.MIN)
