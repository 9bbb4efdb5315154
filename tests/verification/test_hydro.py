"""Hydro-mechanical formulations (u-pw, u-J-pw, u-p'-pw with FPL) against closed forms.

Terzaghi: isochrones (RMS of (pw - exact) / q over 11 probes) and the degree of consolidation
within 1 % at T_v = 0.1, 0.5, 1 (40 rows of P1 triangles, dT_v = 0.01 after an undrained
step), also in axisymmetry.  Mandel: the Mandel-Cryer peak of the centre pressure within 1 %
of the closed form, every probe within 3 % of p0 at every step.  Undrained limit (k -> 0, a
small first step): pw = p0 = sigma B (1 + nu_u) / 3 within 1 % with FPL, a spurious
oscillation of more than 50 % without.  Drained limit (large k): the one-phase settlement.
"""

import dataclasses
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from gpfem_fenicsx.case import CaseError, HydraulicsSpec, LoadedCase, PointProbe, load_case
from gpfem_fenicsx.simulation import run_case as run_loaded
from tests.conftest import ROOT, assert_headline, gpfem, run_case

FORMS = ["u-pw", "u-J-pw", "u-p'-pw"]


def _module(name):
    path = ROOT / "cases" / "verification" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _run(case, out):
    case.validate()
    return run_loaded(LoadedCase(case=case, source=Path("test")), out)


@pytest.mark.parametrize("form", FORMS)
def test_terzaghi_isochrones_and_degree_of_consolidation(form, tmp_path):
    result = run_case("verification/terzaghi", tmp_path, [f"formulation={form}"])
    assert result.exit_code == 0
    checks = result.summary["terzaghi"]
    for tv in ("0.1", "0.5", "1"):
        assert checks[f"Tv_{tv}"]["rms_pressure_error"] < 0.01, (tv, checks)
        assert checks[f"Tv_{tv}"]["degree_error"] < 0.01, (tv, checks)
    # the Kratos GeoMechanics column (40 cells, dT_v = 0.01): RMS 0.0038 q at T_v = 0.2
    assert checks["Tv_0.2"]["rms_pressure_error"] < 0.0038
    if form == "u-J-pw":  # the case's own formulation: its stored headline result
        assert_headline("terzaghi", result)


def test_terzaghi_axisymmetric_oedometer(tmp_path):
    """The same column as a cylinder R <= 0.1: one-dimensional, same series solution."""
    result = run_case("verification/terzaghi", tmp_path, ["analysis=axisymmetric"])
    checks = result.summary["terzaghi"]
    for tv in ("0.1", "0.5", "1"):
        assert checks[f"Tv_{tv}"]["rms_pressure_error"] < 0.01, (tv, checks)
        assert checks[f"Tv_{tv}"]["degree_error"] < 0.01, (tv, checks)


@pytest.mark.parametrize("form", FORMS)
def test_mandel_cryer_effect(form, tmp_path):
    result = run_case("verification/mandel", tmp_path, [f"formulation={form}"])
    assert result.exit_code == 0
    m = result.summary["mandel"]
    assert m["exact_peak_centre_pressure"] > 1.05  # the closed form rises above p0
    assert m["peak_centre_pressure"] == pytest.approx(m["exact_peak_centre_pressure"], rel=0.01)
    assert m["max_pressure_error"] < 0.03
    low, high = m["platen_force_range"]  # the rigid platen carries a sigma
    assert 0.99 < low and high < 1.01
    if form == "u-J-pw":
        assert_headline("mandel", result)


@pytest.mark.parametrize("fpl, bounded", [(1.0, True), (0.0, False)])
def test_undrained_limit_and_fpl(fpl, bounded, tmp_path):
    """k = 1e-12 m^2/(Pa s), first step t* = 1e-12: pw along the bottom against p0.

    With FPL every probe more than two cells (0.05 a) from the drained face is within 1 % of
    p0 and the two next to it within 3 %: the PPP term on the mixed dilatation (u-J-pw, the
    default) leaves 1.9 % there (0.35 % without PPP, 0.28 % for u-pw).  Without FPL the
    field oscillates by more than 50 %.
    """
    mandel = _module("mandel")
    case = mandel.case(early_steps=1, late_steps=1, undrained=1e-12, mobility=1e-12)
    probes = tuple(PointProbe(f"p{i}", 0.025 * i, 0.0) for i in range(41))
    case = dataclasses.replace(
        case,
        output=dataclasses.replace(case.output, point_probes=probes, plots=False),
        hydraulics=dataclasses.replace(case.hydraulics, fpl=fpl),
    )
    row = _run(case, tmp_path).history[0]
    pw = np.array([row[f"pw_p{i}"] for i in range(41)]) / mandel.undrained_pressure()
    interior = pw[:40]  # x = a is drained (pw = 0)
    if bounded:
        assert np.max(np.abs(interior[:38] - 1.0)) < 0.01, interior
        assert np.max(np.abs(interior[38:] - 1.0)) < 0.03, interior
    else:  # unstabilised equal-order P1: the drained face makes the field oscillate
        assert np.max(np.abs(interior - 1.0)) > 0.5, interior
        assert interior.min() < 0.0


def test_drained_limit_equals_one_phase(tmp_path):
    """Mobility 1e-3 m^2/(Pa s): after one step of T_v = 1e3 pw ~ 0 and the drained settlement."""
    terzaghi = _module("terzaghi")
    wet = terzaghi.case(steps=1, tv_end=1.0, undrained_tv=1e3)
    wet = dataclasses.replace(
        wet, hydraulics=dataclasses.replace(wet.hydraulics, intrinsic_permeability=1e-6)
    )
    rows = _run(wet, tmp_path / "wet").history
    dry = dataclasses.replace(wet, formulation="u-J", hydraulics=HydraulicsSpec())
    dry_rows = _run(dry, tmp_path / "dry").history
    q = wet.parameters["load"]
    assert max(abs(rows[-1][f"pw_z{k}"]) for k in range(11)) < 1e-6 * q
    assert rows[-1]["u_top_y"] == pytest.approx(dry_rows[-1]["u_top_y"], rel=1e-6)
    assert -dry_rows[-1]["u_top_y"] == pytest.approx(terzaghi.drained_settlement(wet), rel=1e-6)


def test_total_stress_case_has_no_pore_pressure():
    from gpfem_fenicsx.simulation import build_problem

    case = load_case("verification/hencky_compression").case
    scene, _, _ = build_problem(case)
    assert "pore_pressure" not in scene.spaces
    assert scene.flow is None and not scene.previous


@pytest.mark.parametrize(
    "override, key",
    [
        ("hydraulics.porosity=1.5", "hydraulics.porosity"),
        ("hydraulics.intrinsic_permeability=0", "hydraulics.permeability"),
        ("hydraulics.water_bulk_modulus=-1", "hydraulics.water_bulk_modulus"),
        ("hydraulics.fpl=-1", "hydraulics.fpl"),
        ("formulation=u-J", "hydraulics"),
        ("loading.schedule.0.duration=0", "loading.schedule.0.duration"),
    ],
)
def test_bad_hydraulics_name_the_key(override, key):
    with pytest.raises(CaseError) as err:
        load_case("verification/terzaghi", [override]).case.validate()
    assert err.value.key == key


def test_bad_drained_boundary_is_one_line_error(tmp_path):
    res = gpfem("run", "verification/terzaghi", "--out", str(tmp_path),
                "--set", "hydraulics.drained.0.boundary=roof")  # fmt: skip
    assert res.returncode == 2
    assert res.stderr.strip().startswith("error: hydraulics.drained.0.boundary")
    assert "Traceback" not in res.stderr


def _hencky_oedometric_stretch(E, stress):
    """Stretch l of uniaxial strain (nu = 0) with Cauchy sigma_yy = E ln(l) / l = -stress."""
    stretch = 1.0
    for _ in range(60):
        g = E * np.log(stretch) / stretch + stress
        stretch -= g / (E * (1.0 - np.log(stretch)) / stretch**2)
    return stretch


def test_gravity_column_consolidates_under_its_buoyant_weight(tmp_path):
    """Weight on at t = 0 (hydrostatic pw0, drained top), T_v = 4: pw hydrostatic again and
    the large-strain settlement s = int_0^H (1 - l(Y)) dY with E ln(l)/l = -(gamma_sat -
    gamma_w)(H - Y) (the grains' buoyant weight per reference volume is conserved); both 1e-3.
    """
    terzaghi = _module("terzaghi")
    gw, gs = 9.81e3, 2.0e4
    case = terzaghi.case(steps=40, tv_end=4.0)
    case = dataclasses.replace(
        case, parameters={"load": 0.0},
        hydraulics=dataclasses.replace(case.hydraulics, gravity=True, saturated_unit_weight=gs,
                                       initial_pore_pressure=f"{gw} * (height - y)"),
    )  # fmt: skip
    row = _run(case, tmp_path).history[-1]
    y = np.array([p.y for p in terzaghi.PROBES]) + np.array([row[f"u_z{k}_y"] for k in range(11)])
    top = case.geometry.height + row["u_top_y"]
    pw = np.array([row[f"pw_z{k}"] for k in range(11)])
    assert np.allclose(pw[1:], gw * (top - y[1:]), rtol=1e-3)
    Y = np.linspace(0.0, 1.0, 2001)
    stretch = np.array([_hencky_oedometric_stretch(1e6, (gs - gw) * (1 - v)) for v in Y])
    exact = float(np.sum((1 - stretch[1:] + 1 - stretch[:-1]) / 2 * np.diff(Y)))
    assert -row["u_top_y"] == pytest.approx(exact, rel=1e-3)


@pytest.mark.parametrize("form, tolerance", [("u-pw", 0.01), ("u-J-pw", 0.01), ("u-p'-pw", 0.03)])
def test_cam_clay_undrained_compression_reaches_the_undrained_critical_state(
    form, tolerance, tmp_path
):
    """The Cam clay block (alpha = 0, NC, axisymmetric) with no drained boundary and stiff
    water at 10 % axial strain: isochoric, so p'_f = p'_0 (R0 / 2)^(1 - kappa*/lambda*) and
    q_f = M p'_f (references.md) from the total platen stress, the cell pressure and pw.
    Tolerance 1 %; 3 % for u-p'-pw, whose q lags by 2.5 % (measured): its equilibrium uses the
    PPP-projected nodal p' with the kernel's deviator, and the two part at the critical state
    (beyond it, at 20 % strain, u-p'-pw diverges: a known limitation).
    """
    block = _module("cam_clay_block")
    case = block.case()
    probes = (PointProbe("centre", 0.5, 0.5),)
    case = dataclasses.replace(
        case, formulation=form,
        loading=dataclasses.replace(case.loading, steps=30),
        parameters={**case.parameters, "stretch": 0.9},
        hydraulics=HydraulicsSpec(permeability=1e-12, water_bulk_modulus=1e12),
        output=dataclasses.replace(case.output, point_probes=probes, plots=False),
    )  # fmt: skip
    row = _run(case, tmp_path).history[-1]
    cell, m = case.parameters["cell"], case.material
    sigma_v = block.vertical_stress(case, row)  # total, compression positive
    pw = row["pw_centre"]
    q = sigma_v - cell
    p_eff = (sigma_v + 2 * cell) / 3 - pw
    p_f = cell * (m.preconsolidation_pressure / cell / 2) ** (1 - m.kappa_star / m.lambda_star)
    assert p_eff == pytest.approx(p_f, rel=tolerance)
    assert q == pytest.approx(m.M * p_f, rel=tolerance)
