"""The ParaView collection is complete after every write, and a resumed run continues it."""

from __future__ import annotations

from gpfem_fenicsx.compat import MPI, dolfinx  # noqa: F401  (import guard first)

import numpy as np
from dolfinx import mesh as dmesh

from gpfem_fenicsx.output.fields import FieldWriter, read_series


def _write(writer, msh, t):
    n = msh.geometry.x.shape[0]
    values = np.full((n, 2), t)
    cells = msh.topology.index_map(2).size_local + msh.topology.index_map(2).num_ghosts
    writer.write(msh, t, {"displacement": values}, {"p": np.full(cells, t)})


def test_a_piece_reads_back_with_meshio_binary_with_its_fields(tmp_path):
    """The particles (current positions), the owned cells, a nodal vector (padded to 3
    components for ParaView), a cell tensor (9 components) and the bodies' polygons read back
    exactly; the arrays are binary (zlib), not ASCII."""
    import meshio

    msh = dmesh.create_unit_square(MPI.COMM_WORLD, 3, 2)
    x = msh.geometry.x[:, :2]
    owned = msh.topology.index_map(2).size_local
    ncells = owned + msh.topology.index_map(2).num_ghosts
    tensor = np.arange(ncells * 9, dtype=float).reshape(ncells, 3, 3)
    body = np.array([[0.2, 1.0], [0.6, 1.0], [0.4, 1.4]])
    writer = FieldWriter(tmp_path, MPI.COMM_WORLD)
    writer.write(msh, 0.5, {"displacement": 2.0 * x}, {"cauchy_stress": tensor}, bodies=[body])
    rank = MPI.COMM_WORLD.rank
    piece = meshio.read(tmp_path / f"solution000000_p{rank}.vtu")
    np.testing.assert_array_equal(piece.points[:, :2], x)
    np.testing.assert_array_equal(piece.point_data["displacement"][:, :2], 2.0 * x)
    assert np.all(piece.point_data["displacement"][:, 2] == 0.0)
    np.testing.assert_array_equal(piece.cells_dict["triangle"], msh.geometry.dofmaps[0][:owned])
    np.testing.assert_array_equal(piece.cell_data["cauchy_stress"][0],
                                  tensor[:owned].reshape(owned, 9))  # fmt: skip
    text = (tmp_path / f"solution000000_p{rank}.vtu").read_text()
    assert 'format="binary"' in text and 'format="ascii"' not in text
    if rank == 0:
        bodies = meshio.read(tmp_path / "bodies_solution000000.vtu")
        np.testing.assert_array_equal(bodies.points[bodies.cells[0].data[0], :2], body)
        assert read_series(tmp_path / "bodies.pvd") == [(0.5, "bodies_solution000000.vtu")]


def test_the_collection_lists_every_piece_before_the_series_is_closed(tmp_path):
    """A run killed outright still leaves a .pvd that lists each piece written (dolfinx's own
    file only appears at close); after close it is the same list; every listed piece exists."""
    msh = dmesh.create_unit_square(MPI.COMM_WORLD, 2, 2)
    writer = FieldWriter(tmp_path, MPI.COMM_WORLD)
    for t in (0.0, 0.25):
        _write(writer, msh, t)
    open_series = read_series(tmp_path / "solution.pvd")
    assert open_series == [(0.0, "solution000000.pvtu"), (0.25, "solution000001.pvtu")]
    writer.close()
    assert read_series(tmp_path / "solution.pvd") == open_series
    assert all((tmp_path / f).is_file() for _, f in open_series)


def test_a_resumed_series_keeps_the_entries_up_to_the_checkpoint(tmp_path):
    """Resumed at t = 0.5 from a run that wrote up to 0.75: 0 and 0.5 kept, 0.75 dropped, the
    new pieces under their own name, the old pieces untouched."""
    msh = dmesh.create_unit_square(MPI.COMM_WORLD, 2, 2)
    first = FieldWriter(tmp_path, MPI.COMM_WORLD)
    for t in (0.0, 0.5, 0.75):
        _write(first, msh, t)
    first.close()
    before = (tmp_path / "solution000002.pvtu").read_bytes()
    resumed = FieldWriter(tmp_path, MPI.COMM_WORLD, resume_until=0.5, name="solution_r2")
    _write(resumed, msh, 0.6)
    resumed.close()
    assert read_series(tmp_path / "solution.pvd") == [
        (0.0, "solution000000.pvtu"), (0.5, "solution000001.pvtu"),
        (0.6, "solution_r2000000.pvtu"),
    ]  # fmt: skip
    assert (tmp_path / "solution000002.pvtu").read_bytes() == before
    assert (tmp_path / "solution_r2000000.pvtu").is_file()
