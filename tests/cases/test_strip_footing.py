"""The strip footing case in a short CI mode: outputs, smooth/rough, Ir, distortion stop."""

import json

import pytest

from tests.conftest import gpfem, run_case

SHORT = ["parameters.penetration=0.04", "loading.steps=8", "mesh.size_near=0.125",
         "mesh.size=1.0", "output.fields_every=0", "remeshing.enabled=false"]  # fmt: skip


@pytest.mark.parametrize("friction", ["frictionless", "adhesion"])
def test_short_run_writes_the_engineering_outputs(friction, tmp_path):
    result = run_case("strip_footing", tmp_path, [*SHORT, f"contact.bodies.0.friction={friction}"])
    assert result.exit_code == 0
    last = result.history[-1]
    assert last["displacement"] == pytest.approx(0.04)
    assert last["force"] == pytest.approx(-2 * last["reaction_footing_y"])
    s = result.summary
    assert s["bearing_factor"] == pytest.approx(last["force"] / 1.0e3)
    assert 3.0 < s["bearing_factor"] <= s["peak_bearing_factor"] + 1e-12
    for plot in ("bearing_capacity.png", "force_footing.png", "deformed_mesh.png"):
        assert (tmp_path / "plots" / plot).is_file(), plot
    assert last["u_footing_y"] == pytest.approx(-0.04)  # the body's travel, plotted


def test_a_run_ends_with_nc_and_the_path_of_its_plot(tmp_path):
    res = gpfem("run", "strip_footing", "--out", str(tmp_path), *(f"--set={s}" for s in SHORT))
    assert res.returncode == 0, res.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    last = res.stdout.strip().splitlines()[-1]
    plot = tmp_path / "plots" / "bearing_capacity.png"
    assert last == (f"Nc at z/B = 0.04: {summary['bearing_factor']:.2f} (published at z/B = 1: "
                    f"6.73-7.16); plot: {plot}")  # fmt: skip
    assert plot.is_file()


def test_rough_footing_carries_more_than_smooth(tmp_path):
    """Adhesion alpha = 1 at the base: the load is not below the smooth one."""
    smooth = run_case("strip_footing", tmp_path / "s", SHORT).summary["bearing_factor"]
    sets = [*SHORT, "contact.bodies.0.friction=adhesion"]
    rough = run_case("strip_footing", tmp_path / "r", sets).summary["bearing_factor"]
    assert rough >= smooth * (1 - 1e-6)


def test_stiff_soil_fails_at_small_displacement(tmp_path):
    """Ir = 500: at z/B = 0.04 the load is much closer to 2 + pi than with Ir = 33."""
    soft = run_case("strip_footing", tmp_path / "a", SHORT).summary["bearing_factor"]
    stiff = run_case("strip_footing", tmp_path / "b", [*SHORT, "material.E=1495e3"])
    assert stiff.exit_code == 0
    assert stiff.summary["bearing_factor"] > soft


def test_distortion_stop_keeps_results(tmp_path):
    """A strict angle limit (45 deg: the mesh starts below it) ends the run after the first
    step with status 'distorted' and exit code 0."""
    result = run_case("strip_footing", tmp_path, [*SHORT, "output.stop_min_angle=45"])
    assert result.exit_code == 0
    assert result.summary["status"] == "distorted"
    assert result.summary["steps"] == 1
    assert (tmp_path / "history.csv").exists()


@pytest.mark.mpi
def test_short_run_two_ranks_match_serial(tmp_path):
    """u (the hardest form here) in short mode: the same Nc on 1 and 2 ranks, within 1e3 x
    the residual tolerance (solved to atol 1e-10 here; the case's own 1e-4 is loose)."""
    import json

    from tests.conftest import gpfem

    sets = [a for s in [*SHORT, "formulation=u", "solver.atol=1e-10"] for a in ("--set", s)]
    for np_ in (1, 2):
        res = gpfem("run", "strip_footing", "--out", str(tmp_path / str(np_)), *sets, np=np_)
        assert res.returncode == 0, res.stderr
    s1, s2 = (json.loads((tmp_path / str(k) / "summary.json").read_text()) for k in (1, 2))
    assert s1["bearing_factor"] == pytest.approx(s2["bearing_factor"], rel=1e3 * 1e-10)


@pytest.mark.slow
@pytest.mark.mpi
@pytest.mark.parametrize("form", ["u", "u-p", "u-J", "u-J-p"])
def test_every_form_reaches_the_distortion_limit_on_two_ranks(form, tmp_path):
    """Default mesh, to z/B = 1: status 'distorted' serially and on 2 ranks, same depth and
    Nc (measured z/B = 0.46 / 0.21 / 0.17 / 0.205 for u / u-p / u-J / u-J-p)."""
    import json

    from tests.conftest import gpfem

    for np_ in (1, 2):
        res = gpfem("run", "strip_footing", "--out", str(tmp_path / str(np_)),
                    "--set", f"formulation={form}", "--set", "remeshing.enabled=false",
                    "--set", "mesh.size_near=0.0625", "--set", "material.tolerance=1e-6",
                    "--set", "solver.atol=1e-11", np=np_)  # fmt: skip
        assert res.returncode == 0, res.stderr
    s1, s2 = (json.loads((tmp_path / str(k) / "summary.json").read_text()) for k in (1, 2))
    assert s1["status"] == s2["status"] == "distorted"
    assert s1["depth_over_B"] == pytest.approx(s2["depth_over_B"])
    assert s1["bearing_factor"] == pytest.approx(s2["bearing_factor"], rel=1e-8)


def test_a_result_that_depends_on_the_step_size_is_reported(tmp_path):
    """z/B = 0.3: 6 steps exceed the case's loaded bound on a step's plastic increment
    (``loading.max_plastic_increment``), 30 steps (the default's size) do not; the warning
    is in summary.json and the answer is unchanged by the check."""
    depth = ["parameters.penetration=0.3", "output.fields_every=0", "output.plots=false"]
    coarse = run_case("strip_footing", tmp_path / "a", [*depth, "loading.steps=6"])
    fine = run_case("strip_footing", tmp_path / "b", [*depth, "loading.steps=30"])
    assert coarse.exit_code == 0 and fine.exit_code == 0
    (warning,) = coarse.summary["warnings"]
    assert "loading.max_plastic_increment = 0.15" in warning and "step size" in warning
    assert "warnings" not in fine.summary
