"""Checkpoints: what a run needs to go on from its last converged step.

Written every ``output.checkpoint_every`` steps and where a run stops early.

``DIR/checkpoint/`` holds two files, both written by rank 0 and replaced atomically (a run
killed while writing keeps the previous checkpoint):

- ``state.npz``: the particle cloud gathered in its rank-independent order (positions,
  triangles, tagged boundary edges) with every particle value (``nodal/<name>``: reference
  position, total displacement, the mixed fields, the last step's increments, contact slips)
  and every Gauss-point value (``cell/<name>``: b^e and the hardening variables, the
  kinematic history), as the remesher hands them to a new mesh;
- ``run.json``: the driver's state at that step (load factor, step size and cut-back
  counters, step count, the bodies' positions, the particle manager's counters, wall time).

Because the cloud is rank-independent, a checkpoint written by a serial run resumes on any
number of ranks and the other way round.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gpfem_fenicsx.particles.cloud import NodeCloud

STATE, RUN = "state.npz", "run.json"
#: run.json ``format``: bumped when the contents change incompatibly
FORMAT = 1


@dataclass
class Checkpoint:
    """A loaded checkpoint: the cloud (rank 0 only, None elsewhere) and the driver's state."""

    cloud: NodeCloud | None
    run: dict


def save_checkpoint(directory: Path, cloud: NodeCloud | None, run: dict, rank: int) -> None:
    """Write ``state.npz`` and ``run.json`` into ``directory`` (rank 0; others return)."""
    if rank != 0:
        return
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    arrays = {
        "points": cloud.points,
        "cells": cloud.cells,
        "boundary": cloud.boundary,
        "boundary_tags": cloud.boundary_tags,
        "step": np.array(run["step"]),
        **{f"nodal/{k}": np.asarray(v) for k, v in cloud.nodal.items()},
        **{f"cell/{k}": np.asarray(v) for k, v in cloud.cell_data.items()},
    }
    tmp = directory / (STATE + ".tmp")
    with open(tmp, "wb") as fh:  # a file object: numpy adds no second suffix
        np.savez(fh, **arrays)
    tmp_run = directory / (RUN + ".tmp")
    tmp_run.write_text(json.dumps({"format": FORMAT, **run}, indent=1) + "\n")
    # both carry the step: a run killed between the two replaces leaves a pair that
    # ``load_checkpoint`` refuses rather than mixes
    os.replace(tmp, directory / STATE)
    os.replace(tmp_run, directory / RUN)


class CheckpointError(Exception):
    """A checkpoint that is missing or cannot be read (message: one line)."""


def load_checkpoint(directory: Path, comm) -> Checkpoint:
    """Read a checkpoint: the run state on every rank, the cloud on rank 0.

    Raises:
        CheckpointError: on every rank, when a file is missing, unreadable or of another format.
    """
    directory = Path(directory)
    payload = None
    if comm.rank == 0:
        try:
            payload = _read(directory)
        except CheckpointError as err:
            payload = err
    if comm.rank == 0:
        message = payload if isinstance(payload, Exception) else payload[1]
    else:
        message = None
    run = comm.bcast(message, root=0)
    if isinstance(run, Exception):
        raise run
    return Checkpoint(payload[0] if comm.rank == 0 else None, run)


def _read(directory: Path) -> tuple[NodeCloud, dict]:
    for name in (STATE, RUN):
        if not (directory / name).is_file():
            raise CheckpointError(f"{directory / name} does not exist (the run wrote no "
                                  "checkpoint: set output.checkpoint_every)")  # fmt: skip
    try:
        run = json.loads((directory / RUN).read_text())
    except ValueError as err:
        raise CheckpointError(f"{directory / RUN} is not valid JSON ({err})") from None
    if run.get("format") != FORMAT:
        raise CheckpointError(f"{directory / RUN}: format {run.get('format')!r}, this version "
                              f"reads {FORMAT}")  # fmt: skip
    try:
        with np.load(directory / STATE) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError) as err:
        raise CheckpointError(f"{directory / STATE} cannot be read ({err})") from None
    written_at = int(arrays.pop("step", -1))
    cloud = NodeCloud(
        arrays.pop("points"), arrays.pop("cells"), arrays.pop("boundary"),
        arrays.pop("boundary_tags"),
        {k[6:]: v for k, v in arrays.items() if k.startswith("nodal/")},
        {k[5:]: v for k, v in arrays.items() if k.startswith("cell/")},
    )  # fmt: skip
    if written_at != run.get("step") or cloud.points.shape[0] != run.get("nodes_in_cloud"):
        raise CheckpointError(f"{directory / STATE} does not match {RUN} (a partial write?)")
    return cloud, run
