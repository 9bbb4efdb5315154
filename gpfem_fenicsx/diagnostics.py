"""Mesh-level diagnostics of a solution (no physics): the pressure oscillation indicator."""

from __future__ import annotations

from gpfem_fenicsx.compat import MPI

import numpy as np


def cell_jump_indicator(mesh, values: np.ndarray) -> float:
    """Oscillation of a cell field: RMS jump across interior facets over its RMS variation.

        eta = sqrt(mean_F (v_L - v_R)^2) / sqrt(mean_K (v - mean v)^2)

    over the owned interior facets F and owned cells K.  A smooth field sampled on cells of
    size h gives eta ~ h / L (jumps ~ h |grad v|, variation ~ L |grad v|) and falls under
    refinement; a checkerboard gives eta ~ 2 on any mesh.  ``values`` holds one value per
    local cell (owned and ghost).  0 for a constant field.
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
    if variation <= 0.0:
        return 0.0
    return float(np.sqrt(jump / variation))


def minimum_angle(mesh) -> float:
    """Smallest interior angle (degrees) of all triangles, over all ranks."""
    x = mesh.geometry.x[:, :2]
    cells = mesh.geometry.dofmaps[0]
    ncells = mesh.topology.index_map(mesh.topology.dim).size_local
    p = x[cells[:ncells]]  # (n, 3, 2)
    smallest = 180.0
    if ncells:
        angles = []
        for k in range(3):
            a = p[:, (k + 1) % 3] - p[:, k]
            b = p[:, (k + 2) % 3] - p[:, k]
            cos = np.einsum("ni,ni->n", a, b) / (
                np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
            )
            angles.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
        smallest = float(np.min(angles))
    return mesh.comm.allreduce(smallest, op=MPI.MIN)
