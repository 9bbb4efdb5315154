"""Checkpoints: what a run needs to go on from its last converged step.

Written every ``output.checkpoint_every`` steps and where a run stops early.

``DIR/checkpoint/`` holds two files, written by rank 0 into ``checkpoint.new/`` and swapped
in whole: the previous checkpoint is renamed ``checkpoint.old/``, the new one into place, and
only then is the old one removed, so a run killed at any moment leaves one complete
checkpoint (``load_checkpoint`` takes ``checkpoint/``, else ``.new``, else ``.old``):

- ``state.npz``: the particle cloud gathered in its rank-independent order (positions,
  triangles, tagged boundary edges) with its ``particles.state.ParticleState`` under
  ``state/`` (reference positions, total displacement, the mixed fields, the last step's
  increments, contact slips; b^e, the hardening variables and the kinematic history), as the
  remesher hands them to a new mesh;
- ``run.json``: the driver's state at that step (load factor, step size and cut-back
  counters, step count, the bodies' positions, the particle manager's counters, wall time)
  and the run's identity (``run_id``, also in the folder's ``case.toml``: a resume refuses a
  checkpoint of another run).

Because the cloud is rank-independent, a checkpoint written by a serial run resumes on any
number of ranks and the other way round.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gpfem_fenicsx.particles.cloud import NodeCloud
from gpfem_fenicsx.particles.state import ParticleState
from gpfem_fenicsx.run_state import RunState

STATE, RUN = "state.npz", "run.json"
#: run.json ``format``: bumped when the contents change incompatibly
FORMAT = 3


@dataclass
class Checkpoint:
    """A loaded checkpoint: the cloud (rank 0 only, None elsewhere) and the driver's state."""

    cloud: NodeCloud | None
    run: RunState


def save_checkpoint(directory: Path, cloud: NodeCloud | None, run: RunState, rank: int) -> None:
    """Write ``state.npz`` and ``run.json`` into ``directory`` (rank 0; others return)."""
    if rank != 0:
        return
    directory = Path(directory)
    fresh, previous = _sibling(directory, "new"), _sibling(directory, "old")
    if not directory.exists():  # a swap cut short: its complete checkpoint back in place first
        for other in (fresh, previous):
            try:
                _read(other)
            except CheckpointError:
                continue
            os.replace(other, directory)
            break
    for stale in (fresh, previous):
        if stale.exists():
            shutil.rmtree(stale)
    fresh.mkdir(parents=True)
    arrays = {
        "points": cloud.points,
        "cells": cloud.cells,
        "boundary": cloud.boundary,
        "boundary_tags": cloud.boundary_tags,
        "step": np.array(run.step),
        **{f"state/{k}": np.asarray(v) for k, v in cloud.state.to_npz().items()},
    }
    with open(fresh / STATE, "wb") as fh:  # a file object: numpy adds no second suffix
        np.savez(fh, **arrays)
        fh.flush()
        os.fsync(fh.fileno())
    (fresh / RUN).write_text(json.dumps({"format": FORMAT, **run.to_json()}, indent=1) + "\n")
    if directory.exists():
        os.replace(directory, previous)
    os.replace(fresh, directory)
    if previous.exists():
        shutil.rmtree(previous)


def _sibling(directory: Path, suffix: str) -> Path:
    return directory.with_name(f"{directory.name}.{suffix}")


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
            # killed while swapping a new checkpoint in: the complete new or previous one
            for other in (_sibling(directory, "new"), _sibling(directory, "old")):
                if not directory.exists() and other.is_dir():
                    try:
                        payload = _read(other)
                        break
                    except CheckpointError:
                        continue
    if comm.rank == 0:
        message = payload if isinstance(payload, Exception) else payload[1]
    else:
        message = None
    run = comm.bcast(message, root=0)
    if isinstance(run, Exception):
        raise run
    return Checkpoint(payload[0] if comm.rank == 0 else None, run)


def _read(directory: Path) -> tuple[NodeCloud, RunState]:
    for name in (STATE, RUN):
        if not (directory / name).is_file():
            raise CheckpointError(f"{directory / name} does not exist (the run wrote no "
                                  "checkpoint: set output.checkpoint_every)")  # fmt: skip
    try:
        run = json.loads((directory / RUN).read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as err:
        raise CheckpointError(f"{directory / RUN} is not valid JSON ({err})") from None
    if not isinstance(run, dict) or run.get("format") != FORMAT:
        found = run.get("format") if isinstance(run, dict) else None
        raise CheckpointError(f"{directory / RUN}: format {found!r}, this version "
                              f"reads {FORMAT}")  # fmt: skip
    try:
        state = RunState.from_json({k: v for k, v in run.items() if k != "format"})
    except ValueError as err:
        raise CheckpointError(f"{directory / RUN} {err} (hand-edited?)") from None
    try:
        with np.load(directory / STATE) as data:
            arrays = {k: data[k] for k in data.files}
        written_at = int(arrays.pop("step", -1))
        cloud = NodeCloud(
            arrays.pop("points"), arrays.pop("cells"), arrays.pop("boundary"),
            arrays.pop("boundary_tags"),
            ParticleState.from_npz({k[6:]: v for k, v in arrays.items()
                                    if k.startswith("state/")}),
        )  # fmt: skip
    except Exception as err:  # truncated or foreign: BadZipFile, a missing array, ...
        raise CheckpointError(f"{directory / STATE} cannot be read "
                              f"({type(err).__name__}: {err})") from None  # fmt: skip
    if written_at != state.step or cloud.points.shape[0] != state.nodes_in_cloud:
        raise CheckpointError(f"{directory / STATE} does not match {RUN} (a partial write?)")
    return cloud, state
