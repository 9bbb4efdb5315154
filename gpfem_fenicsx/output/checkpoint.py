"""Checkpoints: what a run needs to go on from its last converged step.

Written every ``output.checkpoint_every`` steps and where a run stops early, as one HDF5 file
``DIR/checkpoint.h5`` (h5py), written by rank 0 as ``checkpoint.h5.new`` and renamed into
place (an atomic replace), so a run killed at any moment leaves the previous complete
checkpoint:

- its datasets: the particle cloud gathered in its rank-independent order (``points``,
  ``cells``, ``boundary``, ``boundary_tags``) and its ``particles.state.ParticleState`` in the
  group ``state`` (reference positions, total displacement, the mixed fields, the last step's
  increments, contact slips; b^e, the hardening variables and the kinematic history), as the
  remesher hands them to a new mesh;
- its attributes: ``format``, ``step`` and ``run``, the driver's ``RunState`` as JSON (load
  factor, step size and cut-back counters, step count, the bodies' positions, the particle
  manager's counters, wall time) with the run's identity (``run_id``, also in the folder's
  ``case.toml``: a resume refuses a checkpoint of another run).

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
from gpfem_fenicsx.particles.state import ParticleState
from gpfem_fenicsx.run_state import RunState

#: the checkpoint's file in a run folder
CHECKPOINT = "checkpoint.h5"
#: ``format`` attribute: bumped when the contents change incompatibly
FORMAT = 4
#: the cloud's datasets
_CLOUD = ("points", "cells", "boundary", "boundary_tags")


@dataclass
class Checkpoint:
    """A loaded checkpoint: the cloud (rank 0 only, None elsewhere) and the driver's state."""

    cloud: NodeCloud | None
    run: RunState


def save_checkpoint(path: Path, cloud: NodeCloud | None, run: RunState, rank: int) -> None:
    """Write ``path`` (``DIR/checkpoint.h5``) atomically (rank 0; others return)."""
    import h5py

    if rank != 0:
        return
    path = Path(path)
    fresh = path.with_name(path.name + ".new")
    with h5py.File(fresh, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["step"] = run.step
        f.attrs["run"] = json.dumps(run.to_json())
        for name in _CLOUD:
            f.create_dataset(name, data=np.asarray(getattr(cloud, name)))
        group = f.create_group("state", track_order=True)  # the fields' order is kept
        for key, values in cloud.state.to_npz().items():
            group.create_dataset(key.replace("/", "|"), data=np.asarray(values))
    with open(fresh, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(fresh, path)


class CheckpointError(Exception):
    """A checkpoint that is missing or cannot be read (message: one line)."""


def load_checkpoint(path: Path, comm) -> Checkpoint:
    """Read a checkpoint: the run state on every rank, the cloud on rank 0.

    Raises:
        CheckpointError: on every rank, when the file is missing, unreadable or of another
            format.
    """
    payload = None
    if comm.rank == 0:
        try:
            payload = _read(Path(path))
        except CheckpointError as err:
            payload = err
    message = (payload if isinstance(payload, Exception) else payload[1]) if comm.rank == 0 \
        else None
    run = comm.bcast(message, root=0)
    if isinstance(run, Exception):
        raise run
    return Checkpoint(payload[0] if comm.rank == 0 else None, run)


def read_run(path: Path) -> dict:
    """The ``run`` attribute of a checkpoint, as JSON data (for tools and tests)."""
    import h5py

    with h5py.File(path, "r") as f:
        return json.loads(f.attrs["run"])


def _read(path: Path) -> tuple[NodeCloud, RunState]:
    import h5py

    if not path.is_file():
        raise CheckpointError(f"{path} does not exist (the run wrote no checkpoint: set "
                              "output.checkpoint_every)")  # fmt: skip
    try:
        with h5py.File(path, "r") as f:
            found = f.attrs.get("format")
            if found != FORMAT:
                raise CheckpointError(f"{path}: format {_plain(found)!r}, this version reads "
                                      f"{FORMAT}")  # fmt: skip
            text, written_at = f.attrs.get("run"), f.attrs.get("step")
            arrays = {name: f[name][()] for name in _CLOUD}
            state = {key.replace("|", "/"): f["state"][key][()] for key in f["state"]}
    except CheckpointError:
        raise
    except Exception as err:  # truncated or foreign: OSError, KeyError, ...
        raise CheckpointError(f"{path} cannot be read ({type(err).__name__}: {err})") from None
    try:
        data = json.loads(text if isinstance(text, str) else "")
    except ValueError as err:
        raise CheckpointError(f"{path}: its run state is not valid JSON ({err})") from None
    try:
        run = RunState.from_json(data)
        cloud = NodeCloud(*(arrays[name] for name in _CLOUD), ParticleState.from_npz(state))
    except (ValueError, KeyError) as err:
        raise CheckpointError(f"{path}: run state {err} (hand-edited?)") from None
    if written_at != run.step or cloud.points.shape[0] != run.nodes_in_cloud:
        raise CheckpointError(f"{path}: its run state does not match its particles "
                              "(hand-edited?)")  # fmt: skip
    return cloud, run


def _plain(value):
    return value.item() if isinstance(value, np.generic) else value
