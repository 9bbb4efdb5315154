"""ParaView fields: one VTK series (``fields/solution.pvd``) whose steps may have different meshes.

Each write is its own ``.pvtu`` (one binary, zlib-compressed ``.vtu`` piece per rank, written
by meshio) referenced from the ``.pvd`` collection, so a remeshed epoch simply writes a new
mesh: ParaView reads the series as one time sequence.  The points are the particles' current
positions and ``displacement`` is their total displacement from their original positions:
the mesh is drawn in its deformed shape as it is (do not Warp By Vector it; to see the
original configuration, warp by ``displacement`` with the scale factor -1).  Nodal fields
are P1 values at the particles; Gauss-point data are written as cell averages.  The time of
an entry is the physical time (s) where the case has a ``loading.schedule``, else the load
factor.  The rigid bodies are a series of their own, ``fields/bodies.pvd``, at the same times.

The collections are rewritten by rank 0 after every write (replaced atomically), so a run
killed outright (SIGKILL, a node failure) leaves series that ParaView opens.  A run resumed
from a checkpoint writes its pieces under a new name (``solution_r<step>``) and keeps the
entries of the series up to the checkpoint in the same ``solution.pvd``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from xml.etree import ElementTree

import numpy as np


class FieldWriter:
    """Write nodal and cell fields of the current mesh at a given time."""

    #: the collections ParaView opens
    INDEX = "solution.pvd"
    BODIES = "bodies.pvd"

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
        #: (time, piece file) of every entry of the collections
        self.entries: list[tuple[float, str]] = []
        self.body_entries: list[tuple[float, str]] = []
        if resume_until is not None and comm.rank == 0:
            self.entries = [e for e in read_series(self.directory / self.INDEX)
                            if e[0] <= resume_until]  # fmt: skip
            self.body_entries = [e for e in read_series(self.directory / self.BODIES)
                                 if e[0] <= resume_until]  # fmt: skip
        self.name = name
        self.writes = 0

    def write(self, mesh, t: float, nodal: dict, cell: dict,
              bodies: Sequence[np.ndarray] = ()) -> None:  # fmt: skip
        """Write one time (collective).

        Args:
            mesh: the current mesh.
            t: the entry's time (physical time, or the load factor).
            nodal: name -> (local geometry nodes, *shape) values at the particles.
            cell: name -> (local cells, *shape) cell values (owned first).
            bodies: the rigid bodies' outlines, (k, 2) polygons (rank 0's are written).
        """
        import meshio

        rank = self.comm.rank
        stem = f"{self.name}{self.writes:06d}"
        owned = mesh.topology.index_map(mesh.topology.dim).size_local
        points = np.zeros((mesh.geometry.x.shape[0], 3))
        points[:, :2] = mesh.geometry.x[:, :2]
        point_data = {k: _vtk_components(np.asarray(v)) for k, v in nodal.items()}
        cell_data = {k: [_vtk_components(np.asarray(v)[:owned])] for k, v in cell.items()}
        piece = meshio.Mesh(points, [("triangle", np.asarray(mesh.geometry.dofmaps[0][:owned]))],
                            point_data=point_data, cell_data=cell_data)  # fmt: skip
        meshio.write(self.directory / f"{stem}_p{rank}.vtu", piece, file_format="vtu",
                     binary=True)  # fmt: skip
        if rank == 0:
            sources = [f"{stem}_p{r}.vtu" for r in range(self.comm.size)]
            _write_pvtu(self.directory / f"{stem}.pvtu", sources, point_data,
                        {k: v[0] for k, v in cell_data.items()})  # fmt: skip
            self.entries.append((float(t), f"{stem}.pvtu"))
            if len(bodies):
                name = f"bodies_{stem}.vtu"
                _write_bodies(self.directory / name, bodies)
                self.body_entries.append((float(t), name))
        self.writes += 1
        self._write_index()
        self.comm.barrier()

    def _write_index(self) -> None:
        """Rewrite the collections with every entry so far (rank 0; atomic replace)."""
        if self.comm.rank != 0:
            return
        _write_collection(self.directory / self.INDEX, self.entries)
        if self.body_entries:
            _write_collection(self.directory / self.BODIES, self.body_entries)

    def close(self) -> None:
        """Write the collections a last time."""
        self._write_index()


def _vtk_components(values: np.ndarray) -> np.ndarray:
    """Values as VTK wants them: vectors with 3 components, tensors as 9 (row major)."""
    if values.ndim == 2 and values.shape[1] == 2:
        return np.column_stack([values, np.zeros(values.shape[0])])
    if values.ndim == 3:
        return values.reshape(values.shape[0], -1)
    return values


def _write_pvtu(path: Path, sources: list[str], point_data: dict, cell_data: dict) -> None:
    """The parallel file listing each rank's piece and the arrays they hold."""

    def arrays(data):
        out = []
        for name, values in data.items():
            components = 1 if values.ndim == 1 else values.shape[1]
            out.append(f'      <PDataArray type="Float64" Name="{name}" '
                       f'NumberOfComponents="{components}"/>')  # fmt: skip
        return out

    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="PUnstructuredGrid" version="0.1" byte_order="LittleEndian">',
             '  <PUnstructuredGrid GhostLevel="0">',
             '    <PPoints><PDataArray type="Float64" NumberOfComponents="3"/></PPoints>',
             "    <PPointData>", *arrays(point_data), "    </PPointData>",
             "    <PCellData>", *arrays(cell_data), "    </PCellData>",
             *(f'    <Piece Source="{source}"/>' for source in sources),
             "  </PUnstructuredGrid>", "</VTKFile>", ""]  # fmt: skip
    path.write_text("\n".join(lines))


def _write_bodies(path: Path, outlines) -> None:
    """The bodies' convex parts as VTK polygons."""
    import meshio

    points, blocks = [], {}
    for outline in outlines:
        outline = np.asarray(outline, dtype=float)
        start = sum(len(p) for p in points)
        points.append(outline)
        blocks.setdefault(outline.shape[0], []).append(np.arange(start, start + len(outline)))
    xyz = np.zeros((sum(len(p) for p in points), 3))
    xyz[:, :2] = np.vstack(points)
    cells = [("polygon", np.array(ids)) for ids in blocks.values()]
    meshio.write(path, meshio.Mesh(xyz, cells), file_format="vtu", binary=True)


def _write_collection(path: Path, entries: list[tuple[float, str]]) -> None:
    lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="1.0">',
             "  <Collection>"]  # fmt: skip
    lines += [f'    <DataSet timestep="{t!r}" part="0" file="{f}" />' for t, f in entries]
    lines += ["  </Collection>", "</VTKFile>", ""]
    tmp = path.with_suffix(".pvd.tmp")
    tmp.write_text("\n".join(lines))
    os.replace(tmp, path)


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
