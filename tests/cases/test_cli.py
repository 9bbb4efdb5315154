"""The CLI contract: listing, validation errors (exit 2, one line), runs, MPI = serial."""

import csv
import json

import pytest

from tests.conftest import ROOT, gpfem

VERIFICATION = [
    "verification/hencky_compression",
    "verification/hencky_simple_shear",
    "verification/thick_cylinder_lame",
    "verification/thick_cylinder_large",
]


def test_list_shows_every_case():
    res = gpfem("list")
    assert res.returncode == 0
    for name in VERIFICATION:
        assert name in res.stdout


@pytest.mark.parametrize(
    ("args", "start"),
    [
        (["validate", "hencky_compression", "--set", "material.nu=0.7"],
         "error: material.nu: must be in (-1, 0.5), got 0.7"),
        (["validate", "hencky_compression", "--set", "material.E=-1"], "error: material.E:"),
        (["validate", "hencky_compression", "--set", "loading.steps=0"], "error: loading.steps:"),
        (["validate", "hencky_compression", "--set", "mesh.size=-2"], "error: mesh.size:"),
        (["validate", "hencky_compression", "--set", "bogus=1"], "error: bogus: unknown key"),
        (["run", "hencky_compression", "--set", "material.E=soft"],
         "error: material.E: expected a number"),
        (["run", "no_such_case"], "error: CASE:"),
        (["validate", "cook", "--set", "formulation=u-q"],
         "error: formulation: must be one of u, u-p, u-J, u-J-p, u-pw, u-J-pw, u-p'-pw; got 'u-q'"),
        (["validate", "cook", "--set", "stabilization=-1"], "error: stabilization: must be >= 0"),
        (["validate", "prandtl", "--set", "mesh.generator=structured"], "error: mesh.size_near:"),
        (["run"], "error:"),
        (["material-test", "--model", "cam_clay", "--path", "undrained_triaxial", "--to", "0.1"],
         "error: material.sigma_v0: Cam clay needs a compressive initial stress"),
        (["material-test", "--model", "tresca", "--path", "bogus", "--to", "0.1"],
         "error: --path: must be one of"),
        (["material-test", "--model", "tresca", "--path", "simple_shear", "--to", "a,b"],
         "error: --to: expected comma-separated numbers"),
        (["material-test", "--model", "clay", "--path", "simple_shear", "--to", "0.1"],
         "error: --model: must be one of"),
        (["material-test", "--model", "tresca", "--path", "simple_shear", "--to", "0.1",
          "--set", "material.Su=-1"], "error: material.Su: must be > 0"),
    ],
)  # fmt: skip
def test_bad_input_exits_2_with_one_line(args, start, tmp_path):
    res = (
        gpfem(*args, "--out", str(tmp_path / "o"))
        if args[0] == "run" and len(args) > 1
        else gpfem(*args)
    )
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith(start)
    assert "Traceback" not in res.stderr + res.stdout


def test_malformed_case_file_exits_2(tmp_path):
    bad = tmp_path / "bad_case.py"
    bad.write_text(
        "from gpfem_fenicsx.case import Case\n\ndef case():\n    return Case(name='x')\n"
    )
    res = gpfem("run", str(bad))
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.startswith("error: CASE: bad_case.py: case() failed: TypeError")


def test_case_path_without_suffix():
    res = gpfem("validate", "cases/verification/cook", "--set", "formulation=u-J-p")
    assert res.returncode == 0, res.stderr


def test_validate_ok():
    res = gpfem("validate", "thick_cylinder_large", "--set", "parameters.expansion=1.5")
    assert res.returncode == 0 and "valid" in res.stdout


def test_version_is_the_installed_package_metadata():
    from importlib.metadata import version

    res = gpfem("--version")
    assert res.returncode == 0 and res.stdout.strip() == f"gpfem-fenicsx {version('gpfem_fenicsx')}"


def test_compile_fills_the_caches_for_every_kernel_and_the_default_forms():
    res = gpfem("compile")
    assert res.returncode == 0, res.stderr
    for label in ("hencky", "tresca, explicit", "tresca, implex", "tresca, implicit",
                  "strip_footing"):  # fmt: skip
        assert label in res.stdout
    assert res.stdout.strip().splitlines()[-1].startswith("compiled in ")


def test_make_run_runs_the_deep_footing():
    """``make run`` runs the strip footing (the main job) by default."""
    import subprocess

    res = subprocess.run(["make", "-n", "run"], cwd=ROOT, capture_output=True, text=True,
                         check=True)  # fmt: skip
    assert "gpfem run strip_footing --out results/strip_footing" in res.stdout


def test_run_prints_error_and_writes_outputs(tmp_path):
    res = gpfem("run", "verification/hencky_simple_shear", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    assert "relative error" in res.stdout
    for name in (
        "case.toml",
        "history.csv",
        "summary.json",
        "fields/solution.pvd",
        "plots/reactions.png",
    ):
        assert (tmp_path / name).exists(), name
    # the resolved case reruns as it is
    res2 = gpfem("validate", str(tmp_path / "case.toml"))
    assert res2.returncode == 0, res2.stderr


def test_gave_up_exits_3(tmp_path):
    res = gpfem("run", "hencky_compression", "--out", str(tmp_path),
                "--set", "parameters.stretch=-0.5", "--set", "loading.max_cuts=2")  # fmt: skip
    assert res.returncode == 3
    assert "gave up" in res.stdout
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "gave_up"


def _history(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def test_material_test_writes_csv_and_plot(tmp_path):
    """``gpfem material-test`` on the seed's CPT clay: CSV columns and the PNG exist."""
    res = gpfem(
        "material-test", "--model", "cam_clay", "--path", "undrained_triaxial", "--to", "0.2",
        "--steps", "50", "--out", str(tmp_path),
        "--set", "material.sigma_v0=57.5e3", "--set", "material.sigma_h0=28.9e3",
        "--set", "material.kappa_star=0.016", "--set", "material.lambda_star=0.1",
        "--set", "material.alpha=23.5", "--set", "material.G0=400e3", "--set", "material.p0=10e3",
        "--set", "material.pc0=70e3",
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    rows = _history(tmp_path / "material_test.csv")
    assert len(rows) == 51
    assert {"eps_a", "p", "q", "eps_v", "eps_q", "pc", "yield_ratio"} <= set(rows[0])
    assert abs(float(rows[-1]["eps_v"])) < 1e-12  # undrained
    assert (tmp_path / "material_test.png").stat().st_size > 10_000


@pytest.mark.mpi
@pytest.mark.parametrize(
    ("name", "rtol"),
    [
        ("verification/hencky_compression", {"reaction_": 1e-7, "u_": 1e-7}),
        ("verification/thick_cylinder_large", {"reaction_": 1e-7, "u_": 1e-7}),
        ("verification/plastic_block", {"reaction_": 1e-6, "u_": 3e-4}),
        ("verification/cam_clay_block", {"reaction_": 1e-6, "u_": 1e-6}),
        ("verification/lame_from_file", {"reaction_": 1e-7, "u_": 1e-7}),
    ],
)
def test_two_ranks_match_serial(name, rtol, tmp_path):
    """The reactions and displacements of serial, at every load factor both runs reached.

    Newton paths (iterations, cut-backs) are not compared: the partition changes round-off.
    Tolerance relative to the largest value of the same family (reactions, displacements) in
    the row: 1e3 x the residual tolerance (1e-7) for elastic cases.  A perfectly plastic
    block at collapse has a unique limit load but not a unique incremental flow field (any
    compatible isochoric field is a mechanism), so there displacements agree to 3e-4 (up to
    1.2e-4 measured on the first step, the partition changing the round-off) and loads to
    1e-6.
    """
    serial = gpfem("run", name, "--out", str(tmp_path / "np1"))
    parallel = gpfem("run", name, "--out", str(tmp_path / "np2"), np=2)
    assert serial.returncode == 0, serial.stderr
    assert parallel.returncode == 0, parallel.stderr
    assert parallel.stdout.count("completed:") == 1  # rank 0 logs only
    h1, h2 = _history(tmp_path / "np1" / "history.csv"), _history(tmp_path / "np2" / "history.csv")
    by_time = {round(float(r["load_factor"]), 12): r for r in h2}
    common = [(r1, by_time[round(float(r1["load_factor"]), 12)]) for r1 in h1
              if round(float(r1["load_factor"]), 12) in by_time]  # fmt: skip
    assert common and float(common[-1][0]["load_factor"]) == pytest.approx(1.0)
    for r1, r2 in common:
        for family in ("reaction_", "u_"):
            keys = [k for k in r1 if k.startswith(family)]
            if not keys:  # a case without reactions (lame_from_file: a pressure load)
                continue
            scale = max(abs(float(r1[k])) for k in keys)
            for key in keys:
                a, b = float(r1[key]), float(r2[key])
                assert abs(a - b) <= rtol[family] * scale, (key, a, b)
    s1, s2 = (json.loads((tmp_path / f"np{n}" / "summary.json").read_text()) for n in (1, 2))
    assert s2["ranks"] == 2
    # the same verified answer: the error against the reference within 1e-6 of serial's
    assert s2["reference"]["relative_error"] == pytest.approx(s1["reference"]["relative_error"],
                                                              abs=1e-6)  # fmt: skip


def test_sigterm_ends_the_run_cleanly_at_a_converged_step(tmp_path):
    """A batch system's SIGTERM (or Ctrl-C) between steps: exit 130, status ``interrupted``,
    and the outputs of a finished run (summary, final state, plots) for the steps done."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    from tests.conftest import ROOT

    out = tmp_path / "run"
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    gpfem_bin = Path(sys.executable).parent / "gpfem"
    proc = subprocess.Popen([str(gpfem_bin), "run", "strip_footing", "--out", str(out)],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    deadline = time.monotonic() + 300
    history = out / "history.csv"
    while time.monotonic() < deadline and proc.poll() is None:
        if history.exists() and len(history.read_text().splitlines()) >= 4:  # 3 steps
            break
        time.sleep(0.2)
    assert proc.poll() is None, "the run ended before it could be signalled"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert summary["message"].startswith("stopped by signal 15")
    rows = list(csv.DictReader(history.open()))
    assert summary["steps"] == len(rows) >= 3
    assert (out / "final_state.npz").exists() and (out / "plots" / "force_footing.png").exists()
