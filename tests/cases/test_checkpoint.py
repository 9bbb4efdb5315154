"""Checkpoints: a run stopped and resumed from its checkpoint ends as the uninterrupted run."""

from __future__ import annotations

import json

import pytest

from gpfem_fenicsx.output.checkpoint import read_run
from tests.conftest import gpfem, run_case

# the PFEM footing in short mode: remeshes at steps 4 and 8, each followed by a relaxation
# window of 4 steps (the transfer imbalance released over the load), rigid contact
FOOTING = ["parameters.penetration=0.12", "loading.steps=12", "output.fields_every=1",
           "output.plots=false", "remeshing.relaxation_steps=4"]  # fmt: skip
COLUMNS = ("load_factor", "imposed_displacement", "reaction_footing_y", "newton_iterations",
           "nodes", "cells", "remeshed")  # fmt: skip


def _stop_after(monkeypatch, steps: int) -> None:
    """A SIGTERM seen before step ``steps + 1`` (the driver's stop request, patched)."""
    from gpfem_fenicsx import simulation

    calls = {"n": 0}

    def agreed(self, comm):
        calls["n"] += 1
        if calls["n"] > steps:
            self.signal = 15
            return True
        return False

    monkeypatch.setattr(simulation._StopRequest, "agreed", agreed)


def _same_rows(resumed, straight, rtol):
    assert len(resumed) == len(straight)
    for a, b in zip(resumed, straight, strict=True):
        for key in COLUMNS:
            assert a[key] == pytest.approx(b[key], rel=rtol, abs=1e-12), (a["step"], key)


def test_a_run_stopped_and_resumed_ends_as_the_uninterrupted_run(tmp_path, monkeypatch):
    """Stopped after step 6 (inside the relaxation window of the remesh at step 4) and
    resumed: the same 12 rows as the straight run (reaction to 1e-9: the resumed mesh is
    rebuilt from the gathered particles, the same triangles in the same order), the same
    remeshes and node counts; history.csv has each step once and the field series lists
    the steps before the stop and after it."""
    from gpfem_fenicsx.case import load_case
    from gpfem_fenicsx.output.fields import read_series
    from gpfem_fenicsx.output.writers import read_history
    from gpfem_fenicsx.simulation import run_case as run

    straight = run_case("strip_footing", tmp_path / "a", FOOTING)
    assert straight.summary["remeshes"] == 2
    with monkeypatch.context() as patch:
        _stop_after(patch, 6)
        stopped = run_case("strip_footing", tmp_path / "b", [*FOOTING, "output.checkpoint_every=5"])
    assert stopped.summary["status"] == "interrupted" and stopped.summary["steps"] == 6
    state = read_run(tmp_path / "b" / "checkpoint.h5")
    assert state["step"] == 6 and state["relaxation"] is not None  # written where it stopped
    resumed = run(load_case(str(tmp_path / "b" / "case.toml")), tmp_path / "b", resume=True)
    assert resumed.exit_code == 0 and resumed.summary["resumed_from_step"] == 6
    assert resumed.summary["steps"] == 12 and resumed.summary["remeshes"] == 2
    rows = read_history(tmp_path / "b" / "history.csv")
    assert [r["step"] for r in rows] == list(range(1, 13))
    _same_rows(rows, straight.history, 1e-9)
    series = read_series(tmp_path / "b" / "fields" / "solution.pvd")
    assert [t for t, _ in series] == pytest.approx([0.0] + [r["load_factor"] for r in rows])
    assert all((tmp_path / "b" / "fields" / f).is_file() for _, f in series)
    assert resumed.summary["bearing_factor"] == pytest.approx(
        straight.summary["bearing_factor"], rel=1e-9
    )


def test_a_distorted_mesh_is_never_checkpointed(tmp_path):
    """The footing without remeshing, pushed 0.2 m in 8 steps, has its smallest angle fall
    from 34 to 17 degrees, below 25 at step 7: the run stops there as 'distorted', and the
    checkpoint stays the periodic one of step 6 (a distorted mesh is no state to go on
    from). Resumed from it with a looser limit, it ends on the straight run's reactions
    (to 1e-6: the resumed mesh numbers the nodes of this gmsh mesh differently)."""
    from gpfem_fenicsx.case import load_case
    from gpfem_fenicsx.output.writers import read_history
    from gpfem_fenicsx.simulation import run_case as run

    settings = ["parameters.penetration=0.2", "loading.steps=8", "mesh.size_near=0.125",
                "mesh.size=1.0", "output.fields_every=0", "output.plots=false",
                "remeshing.enabled=false"]  # fmt: skip
    straight = run_case("strip_footing", tmp_path / "a", settings)
    assert straight.summary["status"] == "completed"
    angles = [r["min_angle"] for r in straight.history]
    assert angles[5] > 25.0 > angles[6]  # the limit falls between steps 6 and 7
    limits = ["output.checkpoint_every=2", "output.stop_min_angle=25"]
    stopped = run_case("strip_footing", tmp_path / "b", [*settings, *limits])
    assert stopped.summary["status"] == "distorted" and stopped.summary["steps"] == 7
    state = read_run(tmp_path / "b" / "checkpoint.h5")
    assert state["step"] == 6
    case = load_case(str(tmp_path / "b" / "case.toml"), ["output.stop_min_angle=5"])
    resumed = run(case, tmp_path / "b", resume=True)
    assert resumed.summary["status"] == "completed" and resumed.summary["resumed_from_step"] == 6
    rows = read_history(tmp_path / "b" / "history.csv")
    assert [r["step"] for r in rows] == list(range(1, 9))
    for a, b in zip(rows, straight.history, strict=True):
        assert a["reaction_footing_y"] == pytest.approx(b["reaction_footing_y"], rel=1e-6)


def test_resume_on_two_ranks_from_a_serial_checkpoint(tmp_path):
    """The checkpoint is rank-independent: the serial run's checkpoint of step 8 (just after
    a remesh; a completed run keeps its last periodic checkpoint) resumed with
    ``mpiexec -n 2 gpfem resume`` ends within solver tolerance of the serial run."""
    out = tmp_path / "run"
    settings = [arg for kv in [*FOOTING, "output.checkpoint_every=8"] for arg in ("--set", kv)]
    done = gpfem("run", "strip_footing", "--out", str(out), *settings)
    assert done.returncode == 0, done.stderr
    serial = json.loads((out / "summary.json").read_text())
    assert read_run(out / "checkpoint.h5")["step"] == 8
    straight = read_rows(out)
    done = gpfem("resume", str(out), np=2)
    assert done.returncode == 0, done.stderr
    parallel = json.loads((out / "summary.json").read_text())
    assert parallel["ranks"] == 2 and parallel["resumed_from_step"] == 8
    rows = read_rows(out)
    assert [r["step"] for r in rows] == list(range(1, 13))
    for a, b in zip(rows, straight, strict=True):
        assert a["reaction_footing_y"] == pytest.approx(b["reaction_footing_y"], rel=1e-5)
        assert a["nodes"] == b["nodes"]
    assert parallel["bearing_factor"] == pytest.approx(serial["bearing_factor"], rel=1e-5)


def read_rows(out):
    from gpfem_fenicsx.output.writers import read_history

    return read_history(out / "history.csv")


def test_resume_refuses_a_folder_without_a_checkpoint_and_a_changed_material(tmp_path):
    """One-line errors, exit 2, nothing written: no checkpoint; a key outside the settings a
    resume may change."""
    out = tmp_path / "run"
    settings = [arg for kv in FOOTING for arg in ("--set", kv)]
    assert gpfem("run", "strip_footing", "--out", str(out), *settings).returncode == 0
    before = (out / "history.csv").read_text()
    done = gpfem("resume", str(out))
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "checkpoint_every" in done.stderr
    assert "Traceback" not in done.stderr
    done = gpfem("resume", str(out), "--set", "material.Su=5000")
    assert done.returncode == 2 and done.stderr.startswith("error: material.Su: cannot change")
    assert (out / "history.csv").read_text() == before


def test_the_rough_sampler_resumes_on_the_same_path(tmp_path, monkeypatch):
    """The state a remesh does not carry by itself: the elastic slips of the adhesion wall,
    the grown active set, the inversion guard.  The CI sampler with a rough wall, stopped
    after four step attempts and resumed, gives the straight run's rows (tube force, sample
    length) to 1e-9."""
    from gpfem_fenicsx.case import load_case
    from gpfem_fenicsx.output.writers import read_history
    from gpfem_fenicsx.simulation import run_case as run

    short = ["parameters.penetration=0.0075", "parameters.mesh_factor=2", "loading.steps=10",
             "contact.bodies.0.friction=adhesion", "output.plots=false"]  # fmt: skip
    straight = run_case("sampler", tmp_path / "a", short)
    with monkeypatch.context() as patch:
        _stop_after(patch, 4)
        stopped = run_case("sampler", tmp_path / "b", [*short, "output.checkpoint_every=100"])
    assert stopped.summary["status"] == "interrupted"
    assert 0 < stopped.summary["steps"] < len(straight.history)
    resumed = run(load_case(str(tmp_path / "b" / "case.toml")), tmp_path / "b", resume=True)
    assert resumed.exit_code == 0
    rows = read_history(tmp_path / "b" / "history.csv")
    assert len(rows) == len(straight.history)
    for a, b in zip(rows, straight.history, strict=True):
        for key in ("load_factor", "tube_force", "sample_length", "nodes", "cutbacks"):
            assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-12), (a["step"], key)


def test_replot_rebuilds_a_killed_run_from_its_checkpoint(tmp_path, monkeypatch):
    """A run killed outright leaves no summary and no final state: ``gpfem replot`` rebuilds
    them from the checkpoint.  The CI sampler stopped after 8 step attempts (its checkpoint
    and its own final state of the same step), then both files deleted: the rebuilt
    centreline strains (from the particles' Almansi strain, the stresses re-evaluated at
    zero increment) are the run's own to 1e-9, the status ``killed``; with no checkpoint
    either, a one-line error."""
    from gpfem_fenicsx.simulation import replot

    short = ["parameters.penetration=0.015", "parameters.mesh_factor=2", "loading.steps=15",
             "output.checkpoint_every=100"]  # fmt: skip
    with monkeypatch.context() as patch:
        _stop_after(patch, 8)
        stopped = run_case("sampler", tmp_path, short)
    assert stopped.summary["status"] == "interrupted"
    for name in ("summary.json", "final_state.npz"):
        (tmp_path / name).unlink()
    summary = replot(tmp_path)
    assert summary["status"] == "killed"
    assert summary["replotted_from_checkpoint_step"] == stopped.summary["steps"]
    own, rebuilt = stopped.summary["sampler_centreline"], summary["sampler_centreline"]
    assert rebuilt["points"] == own["points"] > 0
    for key in ("peak_compression_ahead", "peak_extension_inside"):
        assert rebuilt[key] == pytest.approx(own[key], rel=1e-9)
    assert summary["sampler"]["total_recovery_ratio"] == pytest.approx(
        stopped.summary["sampler"]["total_recovery_ratio"], rel=1e-12
    )
    assert (tmp_path / "final_state.npz").is_file()
    assert (tmp_path / "plots" / "sampler_strain_path.png").is_file()
    (tmp_path / "checkpoint.h5").unlink()
    (tmp_path / "summary.json").unlink()
    done = gpfem("replot", str(tmp_path))
    assert done.returncode == 2 and "checkpoint" in done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
