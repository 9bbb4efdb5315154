"""Each verification case against its closed form or 1-D reference, with stated tolerances."""

import json
import math

import numpy as np
import pytest

from gpfem_fenicsx.analytical import (
    hencky_cylinder_expansion,
    lame_thick_cylinder,
    tresca_cavity_expansion,
)
from tests.conftest import run_case

TOLERANCES = {
    # homogeneous deformations: exact for P1, limited by the Newton tolerance
    "verification/hencky_compression": 1e-8,
    "verification/hencky_simple_shear": 1e-8,
    # P1 at h = wall/20, small strain: the issue asks <= 1 %
    "verification/thick_cylinder_lame": 1e-2,
    # P1 at h = wall/20, a/a0 = 2 (observed 1.2e-5): 1e-3
    "verification/thick_cylinder_large": 1e-3,
    # P1 at h = a0/20, Tresca cavity to a/a0 = 2 (observed 8e-7; the compressibility bound 1e-6)
    "verification/cavity_expansion": 1e-4,
    # P1, h = a/12.5 at the bore of a ring read from a gmsh .geo (observed 2.7e-3): 1 %
    "verification/lame_from_file": 1e-2,
    # P1, h = a/8 within 3 a of a hole in a gmsh OCC polygon (observed 3.8e-3): 1 %
    "verification/cavity_in_a_plate": 1e-2,
    # homogeneous in-plane compression of a gmsh OCC quarter disk: exact for P1 (observed 1e-12)
    "verification/disk_under_pressure": 1e-8,
}


@pytest.mark.parametrize("name", sorted(TOLERANCES))
def test_case_against_reference(name, tmp_path):
    result = run_case(name, tmp_path)
    assert result.exit_code == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    ref = summary["reference"]
    assert ref["relative_error"] <= TOLERANCES[name], ref
    assert summary["steps"] == len(result.history)
    assert (tmp_path / "history.csv").read_text().count("\n") == summary["steps"] + 1
    assert (tmp_path / "fields" / "solution.pvd").exists()
    assert (tmp_path / "case.toml").exists()


def test_large_cylinder_outer_radius(tmp_path):
    result = run_case("verification/thick_cylinder_large", tmp_path)
    ref = result.summary["reference"]
    assert ref["outer_radius_relative_error"] <= 1e-4


def test_simple_shear_normal_stress(tmp_path):
    """Poynting effect: the normal stress of simple shear (sigma_yy = G (ln b)_22 != 0)."""
    ref = run_case("verification/hencky_simple_shear", tmp_path).summary["reference"]
    assert ref["normal_force_top"] == pytest.approx(ref["normal_force_top_reference"], rel=1e-8)
    assert abs(ref["normal_force_top_reference"]) > 100.0  # a real second-order effect


def test_shooting_reference_matches_lame_at_small_expansion():
    """The 1-D shooting solver reduces to Lamé as a/a0 -> 1 (relative 1e-3 at u/a = 1e-4)."""
    E, nu, a0, b0 = 1.0e4, 0.3, 1.0, 2.0
    ref = hencky_cylinder_expansion(a0, b0, a0 * (1 + 1e-4), E, nu)
    lame = lame_thick_cylinder(a0, b0, ref["inner_pressure"], E, nu, [a0, b0])
    assert lame["u_r"][0] == pytest.approx(1e-4, rel=1e-3)
    assert ref["outer_radius"] - b0 == pytest.approx(lame["u_r"][1], rel=1e-3)
    assert ref["sigma_r"][-1] == pytest.approx(0.0, abs=1e-9 * E)
    assert np.all(np.diff(ref["sigma_r"]) > 0)  # compression decays outward


def test_cavity_reference_limits():
    """The large-strain cavity reduces to Lame when elastic and to Gibson-Anderson at large a/a0.

    Elastic, incompressible: p = 2 G (u/a) (1 - a^2/b^2) to O(u/a) (1e-3 at u/a = 1e-4);
    limit (a/a0, b0 -> infinity): p -> Su (1 + ln(G/Su)) to O(Su/G) (5e-3 at G/Su = 100).
    """
    G, su = 100.0, 1.0
    elastic = tresca_cavity_expansion(1.0, 20.0, 1.0 + 1e-4, G, su)
    assert elastic["inner_pressure"] == pytest.approx(2 * G * 1e-4 * (1 - 1 / 400), rel=1e-3)
    limit = tresca_cavity_expansion(1.0, 1e7, 1e4, G, su)
    assert limit["inner_pressure"] == pytest.approx(su * (1 + math.log(G / su)), rel=5e-3)
    # the plastic radius of the default case: r_p^2 = c / (1 - exp(-Su/G)), c = 3 a0^2
    case = tresca_cavity_expansion(1.0, 20.0, 2.0, G, su)
    assert case["plastic_radius"] == pytest.approx(math.sqrt(3 / -math.expm1(-su / G)), rel=1e-12)
    assert 1.0 < case["plastic_radius"] < case["outer_radius"]


def test_step_cut_back_restores_state(tmp_path):
    """A step that fails (2 Newton iterations allowed) is cut and retried; answer still exact."""
    result = run_case(
        "verification/hencky_compression",
        tmp_path,
        ["loading.steps=1", "solver.max_iterations=3", "parameters.stretch=0.3"],
    )
    assert result.exit_code == 0
    assert result.summary["cutbacks"] >= 1
    assert result.summary["reference"]["relative_error"] <= 1e-8


def test_gives_up_with_exit_3_and_keeps_results(tmp_path):
    """Compressing past zero height must fail; converged steps stay in history.csv."""
    result = run_case(
        "verification/hencky_compression",
        tmp_path,
        ["parameters.stretch=-0.5", "loading.max_cuts=3", "loading.steps=5"],
    )
    assert result.exit_code == 3
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "gave_up" and 0 < summary["final_load_factor"] < 2 / 3
    rows = (tmp_path / "history.csv").read_text().strip().splitlines()
    assert len(rows) - 1 == summary["steps"] >= 1


@pytest.mark.parametrize("model", ["tresca", "von_mises"])
@pytest.mark.parametrize("analysis", ["plane_strain", "axisymmetric"])
def test_plastic_block_reaches_the_limit_stress(model, analysis, tmp_path):
    """Kernels inside the solver: limit stress within 1e-3 (Cauchy vs Kirchhoff, J - 1 ~ 1e-4)."""
    result = run_case(
        "verification/plastic_block",
        tmp_path,
        [f"material.model={model}", f"analysis={analysis}", "output.fields_every=0"],
    )
    assert result.exit_code == 0
    assert result.summary["reference"]["relative_error"] <= 1e-3
    # consistent tangent: 1.2-2.1 iterations a step measured (the substep cap keeps the
    # replayed finite-difference tangent consistent on the proportional triaxial path)
    assert result.summary["newton_iterations_per_step"] <= 3


@pytest.mark.parametrize(
    "analysis, overrides",
    [("axisymmetric", []), ("plane_strain", ["parameters.stretch=0.5", "loading.steps=60"])],
)
def test_cam_clay_block_reaches_the_critical_state(analysis, overrides, tmp_path):
    """Drained compression at constant cell pressure: sigma_v at the critical state (1e-4).

    The homogeneous block is also the Gauss-point drained triaxial path: in axisymmetry the
    vertical stress of every step equals the material-test driver's, driven through the
    same axial strains one step each, to 1e-7 (Newton tolerance).
    """
    from gpfem_fenicsx.case import load_case
    from gpfem_fenicsx.material_test import run_material_test

    sets = [f"analysis={analysis}", "output.fields_every=0", *overrides]
    result = run_case("verification/cam_clay_block", tmp_path, sets)
    assert result.exit_code == 0
    assert result.summary["reference"]["relative_error"] <= 1e-4
    assert result.summary["newton_iterations_per_step"] <= 4.5
    if analysis != "axisymmetric":
        return
    case = load_case("verification/cam_clay_block", sets).case
    eps_a = -math.log(case.parameters["stretch"])
    rows = result.history
    solver = np.array([-r["reaction_top_z"] / (0.5 * (1.0 + r["u_right_r"]) ** 2) for r in rows])
    strain = [-math.log(1.0 + r["imposed_displacement"]) for r in rows]
    assert strain[-1] == pytest.approx(eps_a)
    driver = -run_material_test(case.material, "drained_triaxial", strain, 1)["sigma_yy"][1:]
    assert np.allclose(solver, driver, rtol=1e-7), np.max(np.abs(solver / driver - 1))


@pytest.mark.parametrize(
    "name, steps",
    [("verification/plastic_block", (20, 40)), ("verification/cam_clay_block", (40, 80))],
)
def test_implex_in_the_solver_converges_with_the_step(name, steps, tmp_path):
    """IMPLEX blocks: the limit (critical-state) stress error falls >= 2x per halving.

    Measured: Tresca block 8.2e-3 -> 2.1e-3 -> 6.0e-4 for 20, 40, 80 steps; Cam clay block
    1.07e-2 -> 2.7e-3 -> 6.8e-4 for 40, 80, 160 (the extrapolation error is second order on
    these smooth paths).
    """
    errors = []
    for n in steps:
        sets = ["material.integration=implex", f"loading.steps={n}", "output.fields_every=0"]
        result = run_case(name, tmp_path / str(n), sets)
        assert result.exit_code == 0
        errors.append(result.summary["reference"]["relative_error"])
    assert errors[0] / errors[1] > 2.0, errors
    assert errors[1] < 5e-3, errors


def test_material_state_is_written_to_the_fields(tmp_path):
    """Cam clay runs write pc and eps_v^p as cell fields; NC compression hardens pc."""
    import meshio

    result = run_case("verification/cam_clay_block", tmp_path, ["loading.steps=4"])
    assert result.exit_code == 0
    last = meshio.read(sorted((tmp_path / "fields").glob("solution*_p0.vtu"))[-1])
    for name in ("preconsolidation_pressure", "plastic_volumetric_strain", "cauchy_stress"):
        assert name in last.cell_data
    assert last.cell_data["preconsolidation_pressure"][0].min() > 1.0e5 * (1 + 1e-3)  # pc0


def test_the_field_series_time_is_the_physical_time_of_a_consolidation(tmp_path):
    """Terzaghi's schedule: the series' times are the physical times of history.csv, and
    the pore pressure read back equals the nodal state written to final_state.npz."""
    import meshio

    from gpfem_fenicsx.output.fields import read_series

    result = run_case("verification/terzaghi", tmp_path, ["output.fields_every=10"])
    assert result.exit_code == 0
    series = read_series(tmp_path / "fields" / "solution.pvd")
    times = {round(r["physical_time"], 9) for r in result.history} | {0.0}
    assert len(series) > 2 and all(round(t, 9) in times for t, _ in series)
    assert series[-1][0] == pytest.approx(result.history[-1]["physical_time"])
    piece = meshio.read(tmp_path / "fields" / series[-1][1].replace(".pvtu", "_p0.vtu"))
    final = np.load(tmp_path / "final_state.npz")
    order = np.lexsort(piece.points[:, :2].T)
    reference = np.lexsort(final["points"].T)
    np.testing.assert_allclose(piece.point_data["pore_pressure"][order],
                               final["nodal:pore_pressure"][reference], rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("level, below, factor", [(-1.0, 0.5, 1.0), (0.4, 0.2, 0.0),
                                                  (0.1, 0.1, 0.5)])  # fmt: skip
def test_faded_pressure_scales_the_load(level, below, factor, tmp_path):
    """``Pressure.fade_below`` on the inner pressure of the Lame cylinder (face y in [0, 0.1]):
    weight 1 (the ramp ends below the face), 0 (it starts above), and y / 0.1 (mean 0.5).
    The response is linear and the antisymmetric part of the linear load has zero mean radial
    displacement (u_z = 0 on both ends), so the face's mean u_r scales by 1, 0 and 0.5 (2 %)."""
    base = run_case("verification/thick_cylinder_lame", tmp_path / "base").history[-1]
    sets = [f"loading.pressure.0.fade_level={level}", f"loading.pressure.0.fade_below={below}"]
    faded = run_case("verification/thick_cylinder_lame", tmp_path / "faded", sets).history[-1]
    assert faded["u_left_r"] == pytest.approx(factor * base["u_left_r"], rel=2e-2, abs=1e-15)


def test_dirichlet_region_releases_the_platen(tmp_path):
    """The Hencky block's platen is held while its region 0.55 - t >= 0 at the step's start
    (until t = 0.6), then released: sigma_yy at t = 0.6 is the closed form at stretch 0.7
    (1e-8, as the full compression), and the released elastic block returns to its
    stress-free state (reaction and top displacement at solver-tolerance level)."""
    from gpfem_fenicsx.analytical import hencky_plane_strain_compression
    from gpfem_fenicsx.case import load_case

    sets = ["loading.dirichlet.2.region=0.55 - t"]
    case = load_case("verification/hencky_compression", sets).case
    result = run_case("verification/hencky_compression", tmp_path, sets)
    rows = {round(r["load_factor"], 9): r for r in result.history}
    held = rows[0.6]
    width = case.geometry.width + held["u_right_x"]
    exact = hencky_plane_strain_compression(case.material.E, case.material.nu, 0.7)
    assert held["reaction_top_y"] / width == pytest.approx(exact["sigma_yy"], rel=1e-8)
    last = rows[1.0]
    assert abs(last["reaction_top_y"]) <= 1e-6 * abs(held["reaction_top_y"])
    assert abs(last["u_top_y"]) <= 1e-6 * abs(held["u_top_y"])


def test_cavity_remeshing_adds_little_to_the_exact_answer(tmp_path):
    """The Tresca cavity in a quarter annulus (h = a0/4 at the bore) to a/a0 = 2 in 20 steps:
    without remeshing the pressure is within 1 % of the exact large-strain value (0.49 %
    measured); with a remesh every 2 steps (refinement and removal on, the transfer
    imbalance released over one step) the remeshes add <= 0.5 % to that error (0.32 %)."""
    sets = ["parameters.cells_per_radius=4", "loading.steps=20", "output.plots=false"]
    case = "verification/cavity_remesh"
    plain = run_case(case, tmp_path / "a", [*sets, "remeshing.enabled=false"]).summary
    remesh = [*sets, "remeshing.every=2", "remeshing.relaxation_steps=1"]
    remeshed = run_case(case, tmp_path / "b", remesh).summary
    assert plain["reference"]["relative_error"] < 0.01
    assert remeshed["remeshes"] >= 9
    added = remeshed["reference"]["relative_error"] - plain["reference"]["relative_error"]
    assert added <= 0.005, remeshed["reference"]


HOLD_CAVITY = [
    "parameters.cells_per_radius=4", "loading.steps=20", "remeshing.every=3",
    "output.plots=false",
    "loading.dirichlet.2.value=(expansion - 1) * x * minimum(t / 0.75, 1.0)",
    "loading.dirichlet.3.value=(expansion - 1) * y * minimum(t / 0.75, 1.0)",
]  # fmt: skip


@pytest.mark.slow
def test_cavity_remesh_that_splits_bore_edges_keeps_the_held_pressure(tmp_path):
    """The cavity expanded to a = 1.75 a0 and held, remeshed every 3 steps: the remesh at the
    end of loading splits 6 stretched bore edges, and the held bore reaction must stay within
    0.5 % of its value before it until the next remesh (without remeshing it stays within
    0.1 %).  With ``fan_splits`` the split cells are fanned with their state
    (``adapt.fan_cells``); without, they and their neighbours are re-triangulated and
    mapped: -5.2 % on the first held step.
    ``quality_angle`` = 10 degrees keeps the bore's 16-17 degree cells out of the quality
    rebuild, so that this remesh only splits.  The next remesh removes a crowded particle
    near the bore and re-triangulates: its mapping error (a few %) is the transfer's, open."""
    rows = run_case("verification/cavity_remesh", tmp_path,
                    [*HOLD_CAVITY, "remeshing.quality_angle=10",
                     "remeshing.fan_splits=true"]).history  # fmt: skip
    start = next(k for k, r in enumerate(rows) if abs(r["load_factor"] - 0.75) < 1e-9)
    assert rows[start]["remeshed"] and rows[start]["nodes"] > rows[start - 1]["nodes"]
    held = []
    for row in rows[start + 1 :]:
        if row["remeshed"]:
            break
        held.append(row)
    assert len(held) >= 2
    for row in held:
        assert row["reaction_inner_radial"] == pytest.approx(rows[start]["reaction_inner_radial"],
                                                            rel=5e-3)  # fmt: skip


@pytest.mark.parametrize("name", ["verification/terzaghi", "verification/mandel"])
def test_a_swap_to_a_total_stress_form_runs_the_consolidation_cases(name, tmp_path):
    """``--set formulation=u-J --set hydraulics=none`` on a consolidation case: it runs; the
    reference, which needs the pore pressure, is not computed, and the log says why (a
    traceback before)."""
    from tests.conftest import gpfem

    res = gpfem("run", name, "--out", str(tmp_path), "--set", "formulation=u-J",
                "--set", "hydraulics=none")  # fmt: skip
    assert res.returncode == 0 and "Traceback" not in res.stderr + res.stdout, res.stderr
    assert "reference() needs the history column 'pw_" in res.stdout
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "completed" and "reference" not in summary
