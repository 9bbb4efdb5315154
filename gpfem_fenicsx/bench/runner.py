"""Run one case for a benchmark, quietly, and keep what the tables need."""

from __future__ import annotations

import logging
import math
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

#: overrides every benchmark run takes: no fields, no plots (they would be timed)
QUIET = ("output.fields_every=0", "output.plots=false")


@dataclass
class BenchRun:
    """The outcome of one benchmark run."""

    case: str
    overrides: tuple[str, ...]
    status: str
    exit_code: int
    summary: dict = field(default_factory=dict)
    message: str = ""

    @property
    def converged(self) -> bool:
        """The run reached its final time."""
        return self.exit_code == 0 and self.status == "completed"

    def get(self, key: str, default=math.nan):
        """A summary entry (``a.b`` for nested ones), or ``default``."""
        value = self.summary
        for part in key.split("."):
            if not isinstance(value, dict) or part not in value:
                return default
            value = value[part]
        return value


def run_one(case: str, overrides: list[str] | tuple[str, ...], out: Path | None = None,
            verbose: bool = False) -> BenchRun:  # fmt: skip
    """Run ``case`` with ``overrides`` in this process (serial or the current MPI world).

    A bad override (``CaseError``) is recorded as status ``invalid``, an exception from the
    solver stack as ``crashed``: a study goes on with its other runs.
    """
    from gpfem_fenicsx.case import CaseError, load_case
    from gpfem_fenicsx.output.log import get_logger
    from gpfem_fenicsx.simulation import run_case

    overrides = tuple(overrides) + QUIET
    logger = get_logger()
    level = logger.level
    if not verbose:
        logger.setLevel(logging.WARNING)
    try:
        loaded = load_case(case, list(overrides))
        with tempfile.TemporaryDirectory(prefix="gpfem_bench_") as tmp:
            result = run_case(loaded, Path(out) if out is not None else Path(tmp))
        summary = result.summary
        return BenchRun(case, overrides, summary.get("status", "?"), result.exit_code, summary,
                        summary.get("message", ""))  # fmt: skip
    except CaseError as err:
        return BenchRun(case, overrides, "invalid", 2, message=str(err))
    except Exception as err:  # a benchmark records a crash and goes on
        return BenchRun(case, overrides, "crashed", 1, message=f"{type(err).__name__}: {err}")
    finally:
        logger.setLevel(level)


def run_cli(case: str, overrides, out: Path) -> int:
    """``gpfem run case --out out --set ...`` in its own process (one thread); its exit code.

    Studies that run two cases at a time use it: each run then has a core and a numba and
    PETSc state of its own, and writes its usual results folder.
    """
    args = [str(Path(sys.executable).parent / "gpfem"), "run", case, "--out", str(out), "--force"]
    for item in overrides:
        args += ["--set", item]
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    return subprocess.run(args, capture_output=True, text=True, env=env).returncode
