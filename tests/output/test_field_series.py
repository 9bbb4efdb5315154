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
    writer.write(msh, t, {"displacement": (values, (2,))}, {"p": np.full(cells, t)})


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
