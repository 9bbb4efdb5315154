"""``cluster/gpfem.slurm``: a run as a chain of batch jobs, each stopped at its time limit.

Slurm is replaced by two stand-ins on PATH: ``srun`` runs the command (and, for the first job,
sends it the SIGTERM that ``--signal=TERM@300`` would, once a few steps are written);
``sbatch`` records the job it is asked to submit.  The chain must end as the uninterrupted run.
"""

from __future__ import annotations

import csv
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from tests.cases.test_checkpoint import COLUMNS, FOOTING
from tests.conftest import ROOT, run_case

SCRIPT = ROOT / "cluster" / "gpfem.slurm"

SRUN = """#!{python}
import os, pathlib, signal, subprocess, sys, time
proc = subprocess.Popen(sys.argv[1:])
rows = int(os.environ.get("STOP_AFTER_ROWS", "0"))
history = pathlib.Path(os.environ["OUT"]) / "history.csv"
while rows and proc.poll() is None:
    if history.exists() and len(history.read_text().splitlines()) > rows:
        proc.send_signal(signal.SIGTERM)  # what --signal=TERM@300 sends before the time limit
        break
    time.sleep(0.05)
sys.exit(proc.wait())
"""
SBATCH = """#!/bin/sh
echo "$OUT $*" >> "$SBATCH_LOG"
"""


def _tool(folder: Path, name: str, text: str) -> None:
    path = folder / name
    path.write_text(text)
    path.chmod(path.stat().st_mode | stat.S_IEXEC)


def _job(env: dict, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(SCRIPT), *args], env=env, cwd=ROOT, capture_output=True,
                          text=True, timeout=600)  # fmt: skip


def test_a_job_stopped_at_its_time_limit_is_resumed_by_the_next_one(tmp_path):
    tools = tmp_path / "bin"
    tools.mkdir()
    _tool(tools, "srun", SRUN.format(python=sys.executable))
    _tool(tools, "sbatch", SBATCH)
    out, log = tmp_path / "footing", tmp_path / "sbatch.log"
    env = dict(os.environ, PATH=f"{tools}:{os.environ['PATH']}", CASE="strip_footing",
               OUT=str(out), GPFEM=str(Path(sys.executable).parent / "gpfem"),
               CHECKPOINT_EVERY="5", GPFEM_JOB_SCRIPT=str(SCRIPT), SBATCH_LOG=str(log),
               SLURM_JOB_ID="1")  # fmt: skip
    sets = [arg for s in FOOTING for arg in ("--set", s)]
    first = _job(dict(env, STOP_AFTER_ROWS="6"), *sets)
    assert first.returncode == 130, first.stderr[-2000:]
    assert (out / "checkpoint.h5").is_file()
    submitted = log.read_text().splitlines()
    assert len(submitted) == 1 and submitted[0].startswith(str(out)) and str(SCRIPT) in submitted[0]
    second = _job(env)
    assert second.returncode == 0, second.stderr[-2000:]
    assert "resuming" in second.stdout
    assert len(log.read_text().splitlines()) == 1  # a completed run submits nothing
    rows = list(csv.DictReader((out / "history.csv").open()))
    assert [int(r["step"]) for r in rows] == list(range(1, 13))
    straight = run_case("strip_footing", tmp_path / "straight", FOOTING).history[-1]
    for key in COLUMNS:
        assert float(rows[-1][key]) == pytest.approx(float(straight[key]), rel=1e-9, abs=1e-12)


def test_a_folder_with_a_run_but_no_checkpoint_is_not_overwritten(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "case.toml").write_text("# an earlier run\n")
    env = dict(os.environ, CASE="strip_footing", OUT=str(out))
    job = _job(env)
    assert job.returncode == 2 and "without a checkpoint" in job.stderr
    assert (out / "case.toml").read_text() == "# an earlier run\n"
