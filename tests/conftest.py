"""Shared fixtures: run cases in-process into a temporary directory."""

from __future__ import annotations

import gc
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# every reuse of a compiled form for a later mesh epoch is checked against FFCx's signature
# (``gpfem_fenicsx.compiled_forms``), in this process and in the runs it starts
os.environ.setdefault("GPFEM_VERIFY_FORMS", "1")
BIN = Path(sys.executable).parent


@pytest.fixture(autouse=True)
def _collect():
    yield
    gc.collect()


def run_case(name: str, out: Path, overrides: list[str] | None = None):
    """Load and run a case in this process; returns the RunResult."""
    from gpfem_fenicsx.case import load_case
    from gpfem_fenicsx.simulation import run_case as _run

    return _run(load_case(name, overrides or []), out)


def assert_headline(key: str, result) -> None:
    """The run's headline quantities are within the tolerances of ``references/headline.json``
    (``gpfem bench references --update`` stores an intended change)."""
    from gpfem_fenicsx.bench import references

    measured = references.measure(key, result.summary, result.history)
    moved = references.deviations(key, measured)
    assert not moved, "\n".join(moved)


def gpfem(*args: str, np: int = 1, cwd: Path = ROOT, timeout: float = 600):
    """Run the gpfem CLI in a subprocess (under mpiexec when np > 1)."""
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    cmd = [str(BIN / "gpfem"), *args]
    if np > 1:
        mpiexec = shutil.which("mpiexec", path=str(BIN)) or "mpiexec"
        cmd = [mpiexec, "-n", str(np), *cmd]
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
