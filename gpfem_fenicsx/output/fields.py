"""ParaView fields: one VTK series (``fields/solution.pvd``) whose steps may have different meshes.

Each write is its own ``.vtu``/``.pvtu`` piece referenced from the ``.pvd`` collection, so a
remeshed epoch simply writes a new mesh: ParaView reads the series as one time sequence.
Nodal fields are P1; Gauss-point data are written as cell (DG0) averages.
"""

from __future__ import annotations

from pathlib import Path

from gpfem_fenicsx.compat import dolfinx  # noqa: F401  (import guard first)

import numpy as np
from dolfinx import fem
from dolfinx.io import VTKFile


class FieldWriter:
    """Write nodal and cell fields of the current mesh at a given time."""

    def __init__(self, directory: Path, comm):
        self.directory = directory
        self.comm = comm
        if comm.rank == 0:
            directory.mkdir(parents=True, exist_ok=True)
        comm.barrier()
        self._file = VTKFile(comm, str(directory / "solution.pvd"), "w")
        self._cache_mesh = None
        self._functions: dict[str, fem.Function] = {}
        self.writes = 0

    def _function(self, mesh, name: str, family: str, shape: tuple[int, ...]) -> fem.Function:
        if self._cache_mesh is not mesh:
            self._cache_mesh = mesh
            self._functions = {}
        if name not in self._functions:
            degree = 0 if family == "DG" else 1
            V = fem.functionspace(mesh, (family, degree, shape))
            self._functions[name] = fem.Function(V, name=name)
        return self._functions[name]

    def write(self, mesh, t: float, nodal: dict, cell: dict) -> None:
        """Write one time.

        Args:
            mesh: the current mesh.
            t: time (or load factor) of the step.
            nodal: name -> (values in the P1 vector layout, shape) for P1 fields.
            cell: name -> (per-cell values (num local+ghost cells, *shape)) for DG0 fields.
        """
        functions = []
        for name, (values, shape) in nodal.items():
            fn = self._function(mesh, name, "Lagrange", shape)
            fn.x.array[:] = np.asarray(values).ravel()
            functions.append(fn)
        for name, values in cell.items():
            values = np.asarray(values)
            fn = self._function(mesh, name, "DG", tuple(values.shape[1:]))
            dofs = fn.function_space.dofmap.list[:, 0]
            bs = fn.function_space.dofmap.bs
            fn.x.array.reshape(-1, bs)[dofs] = values.reshape(values.shape[0], -1)
            functions.append(fn)
        self._file.write_function(functions, t)
        self.writes += 1

    def close(self) -> None:
        """Close the series."""
        self._file.close()
