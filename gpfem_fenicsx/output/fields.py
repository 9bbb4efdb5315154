"""ParaView fields: one VTK series (``fields/solution.pvd``) whose steps may have different meshes.

Each write is its own ``.vtu``/``.pvtu`` piece referenced from the ``.pvd`` collection, so a
remeshed epoch simply writes a new mesh: ParaView reads the series as one time sequence.
Nodal fields are P1; Gauss-point data are written as cell (DG0) averages.

dolfinx's ``VTKFile`` writes its ``.pvd`` only when it is closed, so a run killed outright
(SIGKILL, a node failure) would leave pieces that no collection lists.  The collection is
therefore rewritten by rank 0 after every write (``solution.pvd``, replaced atomically).  A run
resumed from a checkpoint writes its pieces under a new name (``solution_r<step>``) and keeps
the entries of the series up to the checkpoint in the same ``solution.pvd``.
"""

from __future__ import annotations

import os
from pathlib import Path
from xml.etree import ElementTree

from gpfem_fenicsx.compat import dolfinx  # noqa: F401  (import guard first)

import numpy as np
from dolfinx import fem
from dolfinx.io import VTKFile


class FieldWriter:
    """Write nodal and cell fields of the current mesh at a given time."""

    #: the collection ParaView opens
    INDEX = "solution.pvd"

    def __init__(self, directory: Path, comm, resume_until: float | None = None,
                 name: str = "solution"):  # fmt: skip
        """Open the series in ``directory``.

        ``resume_until``: continue an existing series (a resumed run), keeping its entries up to
        this time; ``name`` then has to differ from the earlier pieces' (they are not touched).
        """
        self.directory = Path(directory)
        self.comm = comm
        if comm.rank == 0:
            self.directory.mkdir(parents=True, exist_ok=True)
        comm.barrier()
        #: (time, piece file) of every entry of the collection
        self.entries: list[tuple[float, str]] = []
        if resume_until is not None and comm.rank == 0:
            self.entries = [e for e in read_series(self.directory / self.INDEX)
                            if e[0] <= resume_until]  # fmt: skip
        self.name = name
        self._file = VTKFile(comm, str(self.directory / f"{name}.pvd"), "w")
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
        self.entries.append((float(t), f"{self.name}{self.writes:06d}.pvtu"))
        self.writes += 1
        self._write_index()

    def _write_index(self) -> None:
        """Rewrite ``solution.pvd`` with every entry so far (rank 0; atomic replace)."""
        if self.comm.rank != 0:
            return
        lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="1.0">',
                 "  <Collection>"]  # fmt: skip
        lines += [f'    <DataSet timestep="{t!r}" part="0" file="{f}" />' for t, f in self.entries]
        lines += ["  </Collection>", "</VTKFile>", ""]
        path = self.directory / self.INDEX
        tmp = path.with_suffix(".pvd.tmp")
        tmp.write_text("\n".join(lines))
        os.replace(tmp, path)

    def close(self) -> None:
        """Close the series (dolfinx writes its own collection then: ours is written last)."""
        self._file.close()
        self._write_index()


def read_series(path: Path) -> list[tuple[float, str]]:
    """(time, piece file) of the entries of a ``.pvd`` collection ([] if there is none)."""
    path = Path(path)
    if not path.is_file():
        return []
    try:
        root = ElementTree.parse(path).getroot()
        return [(float(ds.get("timestep")), str(ds.get("file"))) for ds in root.iter("DataSet")]
    except (ElementTree.ParseError, TypeError, ValueError) as err:
        from gpfem_fenicsx.case.errors import CaseError

        raise CaseError("DIR", f"{path} is not a readable ParaView collection ({err}); "
                        "delete it to go on without the earlier series") from None  # fmt: skip
