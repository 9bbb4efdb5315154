"""A run's output folder: checked before any work, and never mixed with an earlier run.

``gpfem run`` writes ``RUN_OUTPUTS`` into its folder.  A folder that already holds any of
them is refused unless ``--force`` is given, which removes those entries (and only those: a
folder a user points at by mistake keeps its other files) before the run starts.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from gpfem_fenicsx.case.errors import CaseError

#: what a run writes into its folder (``checkpoint.h5.new``: a checkpoint being written)
RUN_OUTPUTS = ("case.toml", "history.csv", "summary.json", "final_state.npz", "fields",
               "plots", "checkpoint.h5", "checkpoint.h5.new")  # fmt: skip


def check_writable_folder(out: Path, key: str = "--out") -> None:
    """``out`` is, or can be made, a folder this process can write into (one-line errors)."""
    out = Path(out)
    for parent in [out, *out.parents]:
        if parent.exists() and not parent.is_dir():
            where = "is" if parent == out else f"lies under {parent}, which is"
            raise CaseError(key, f"{out} {where} a file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise CaseError(key, f"cannot create {out}: {err.strerror or err}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise CaseError(key, f"{out} is not writable")


def earlier_outputs(out: Path) -> list[str]:
    """The entries of ``RUN_OUTPUTS`` present in ``out``."""
    return [name for name in RUN_OUTPUTS if (Path(out) / name).exists()]


def prepare_run_folder(out: Path, force: bool) -> None:
    """Make ``out`` ready for a new run: refuse an earlier run's outputs, or remove them.

    Raises:
        CaseError: ``out`` cannot be written, or holds an earlier run and ``force`` is off.
    """
    check_writable_folder(out)
    found = earlier_outputs(out)
    if not found:
        return
    if not force:
        raise CaseError("--out", f"{out} holds an earlier run ({', '.join(found)}): choose "
                        "another --out, resume it with gpfem resume, or add --force to "
                        "replace it")  # fmt: skip
    for name in found:
        path = Path(out) / name
        try:
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()
        except OSError as err:
            raise CaseError("--out", f"cannot remove {path}: {err.strerror or err}") from None
