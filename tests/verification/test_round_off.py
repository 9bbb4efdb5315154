"""Answers that do not depend on the machine: round-off perturbations and long step sequences.

Another CPU changes the BLAS kernels, the summation order and so the round-off of every
factorisation.  Here the same perturbations are made on one machine: OpenBLAS's kernels for
other CPU generations (``OPENBLAS_CORETYPE``), and 1, 2 and 3 ranks.  The hydro-mechanical
and mixed cases must converge under all of them and agree within a tolerance derived from
the solver's (``RESULT_TOLERANCE``), never by comparing Newton paths.
"""

import csv
import json

import pytest

from gpfem_fenicsx.case.schema import SolverSpec
from tests.conftest import gpfem, run_case

#: results of converged runs agree to 1e3 x the residual tolerance (relative to their scale)
RESULT_TOLERANCE = 1e3 * SolverSpec().atol

CASES = [
    ("terzaghi", "u-p'-pw", lambda s: (s["terzaghi"]["Tv_0.2"]["rms_pressure_error"],
                                       s["terzaghi"]["Tv_0.2"]["degree"])),
    ("mandel", "u-J-pw", lambda s: (s["mandel"]["peak_centre_pressure"],
                                    s["mandel"]["max_pressure_error"])),
    ("cook", "u-J-p", lambda s: (s["reference"]["computed"], s["pressure_oscillation"])),
]  # fmt: skip


def _run(name, form, out, np_=1):
    res = gpfem("run", f"verification/{name}", "--set", f"formulation={form}",
                "--out", str(out), np=np_)  # fmt: skip
    assert res.returncode == 0, res.stdout[-1500:] + res.stderr[-1500:]
    return json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("name, form, values", CASES, ids=[c[0] for c in CASES])
def test_blas_kernels_of_other_cpus_give_the_same_answer(name, form, values, tmp_path,
                                                         monkeypatch):  # fmt: skip
    """Haswell (AVX2), Sandybridge (AVX) and Nehalem (SSE4.2) kernels: every run of the
    hydro-mechanical and the three-field mixed case converges and the results agree within
    RESULT_TOLERANCE.

    Before the hydro forms kept their PPP term, u-p'-pw's Jacobian was singular (condition
    8.6e17) and its first Newton residual on the Terzaghi column varied 3000-fold with the
    kernels (2.7e-9 to 2.7e-6); on an Intel Xeon the run gave up.  Measured now: equal to
    1e-13.
    """
    results = []
    for core in ("Haswell", "Sandybridge", "Nehalem"):
        monkeypatch.setenv("OPENBLAS_CORETYPE", core)
        results.append(values(_run(name, form, tmp_path / core)))
    for other in results[1:]:
        for a, b in zip(results[0], other, strict=True):
            assert b == pytest.approx(a, rel=RESULT_TOLERANCE)


@pytest.mark.mpi
@pytest.mark.parametrize("name, form, values", CASES, ids=[c[0] for c in CASES])
def test_one_two_and_three_ranks_give_the_same_answer(name, form, values, tmp_path):
    """The partition changes the summation order; measured agreement 1e-13."""
    serial = values(_run(name, form, tmp_path / "1"))
    for np_ in (2, 3):
        parallel = values(_run(name, form, tmp_path / str(np_), np_=np_))
        for a, b in zip(serial, parallel, strict=True):
            assert b == pytest.approx(a, rel=RESULT_TOLERANCE)


def _newton_per_step(out):
    with open(out / "history.csv") as handle:
        return [int(float(row["newton_iterations"])) for row in csv.DictReader(handle)]


def _thousand_steps(form, rows, tmp_path):
    """Terzaghi with 100 and 1000 steps (dT_v = 1e-3), default solver: per run the exit code,
    the fewest Newton iterations in a step and the RMS pw error at T_v = 0.2.

    Before: u-J-pw gave up at T_v = 0.0066 (20 rows) and 0.207 (40 rows), and with a tighter
    tolerance 583 of 1001 steps were accepted without a Newton update.
    """
    runs = {}
    for steps in (100, 1000):
        out = tmp_path / f"{steps}"
        sets = [f"formulation={form}", f"mesh.size={1.0 / rows}",
                f"loading.schedule.1.steps={steps}"]  # fmt: skip
        result = run_case("verification/terzaghi", out, sets)
        error = result.summary.get("terzaghi", {}).get("Tv_0.2", {}).get("rms_pressure_error")
        runs[steps] = (result.exit_code, min(_newton_per_step(out)), error)
    return runs


@pytest.mark.parametrize("form", ["u-pw", "u-J-pw", "u-p'-pw"])
def test_terzaghi_with_a_thousand_steps_converges(form, tmp_path):
    """20 rows: both runs complete, every step takes a Newton update, and the 1000-step error
    is at most twice the 100-step one (measured RMS at T_v = 0.2: 6.2-6.8e-4)."""
    runs = _thousand_steps(form, 20, tmp_path)
    assert [code for code, _, _ in runs.values()] == [0, 0]
    assert min(fewest for _, fewest, _ in runs.values()) >= 1
    assert runs[1000][2] <= 2.0 * runs[100][2], runs


@pytest.mark.slow
@pytest.mark.parametrize("form", ["u-pw", "u-J-pw", "u-p'-pw"])
def test_terzaghi_with_a_thousand_steps_converges_on_40_rows(form, tmp_path):
    """40 rows, the same checks (measured RMS at T_v = 0.2: 2.5-2.7e-4)."""
    runs = _thousand_steps(form, 40, tmp_path)
    assert [code for code, _, _ in runs.values()] == [0, 0]
    assert min(fewest for _, fewest, _ in runs.values()) >= 1
    assert runs[1000][2] <= 2.0 * runs[100][2], runs


def test_stress_units_do_not_change_the_answer(tmp_path):
    """The Terzaghi column in kPa instead of Pa (E, q, K_w / 1000, permeability x 1000, so
    c_v is the same): the same isochrones within RESULT_TOLERANCE and a Newton update in
    every step.  (The old absolute tolerance E L was 1000 times looser in kPa.)"""
    kpa = ["material.E=1000", "parameters.load=1", "hydraulics.water_bulk_modulus=2.2e6",
           "hydraulics.intrinsic_permeability=1.17982e-12"]  # fmt: skip
    runs = {}
    for name, sets in (("Pa", []), ("kPa", kpa)):
        result = run_case("verification/terzaghi", tmp_path / name,
                          ["formulation=u-J-pw", *sets])  # fmt: skip
        assert result.exit_code == 0
        assert min(_newton_per_step(tmp_path / name)) >= 1
        runs[name] = result.summary["terzaghi"]
    for tv in ("0.1", "0.2", "0.5", "1"):
        for key in ("rms_pressure_error", "degree"):
            expected = runs["Pa"][f"Tv_{tv}"][key]
            tolerance = pytest.approx(expected, rel=RESULT_TOLERANCE, abs=RESULT_TOLERANCE)
            assert runs["kPa"][f"Tv_{tv}"][key] == tolerance
