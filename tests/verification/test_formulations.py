"""Mixed formulations: locking (Cook), pressure oscillations (PPP on/off), limit loads.

References: ../shared/references.md ("Cook's membrane", "Strip footing").
"""

import math

import pytest

from gpfem_fenicsx.case.schema import SolverSpec
from tests.conftest import gpfem, run_case

MIXED = ("u-p", "u-J", "u-J-p")
COOK_REF = 8.0e-3  # m per unit load scale (small strain, references.md)


def _cook(form, n, tmp_path, *extra):
    result = run_case(
        "verification/cook",
        tmp_path / f"{form}_{n}",
        [f"formulation={form}", f"mesh.divisions={n}", "output.fields_every=0", *extra],
    )
    assert result.exit_code == 0
    return result.summary


@pytest.mark.parametrize("form", MIXED)
def test_cook_mixed_forms_converge_to_the_reference(form, tmp_path):
    """Tip displacement at 16, 32, 64 per side: monotone, within 3 % at 32, and the
    Richardson estimate (observed order) within 1.5 % of 8.0 mm.

    Measured: u-p / u-J 7.433, 7.825, 7.973 (estimate 8.06); u-J-p 8.214, 8.149, 8.122
    (estimate 8.10, from above: PPP on both scalar equations).
    """
    tips = [_cook(form, n, tmp_path)["reference"]["computed"] for n in (16, 32, 64)]
    d1, d2 = tips[1] - tips[0], tips[2] - tips[1]
    assert d1 * d2 > 0 and abs(d2) < abs(d1)  # monotone, converging
    assert abs(tips[1] - COOK_REF) / COOK_REF < 0.03
    ratio = d1 / d2
    estimate = tips[2] + d2 / (ratio - 1.0)
    assert abs(estimate - COOK_REF) / COOK_REF < 0.015, (tips, estimate)


def test_cook_displacement_formulation_locks(tmp_path):
    """P1 ``u`` at nu = 0.4999: 2.2 / 2.35 mm at 16 / 32 per side, under 35 % of 8.0 mm,
    with a checkerboard mean stress (indicator ~2)."""
    for n in (16, 32):
        summary = _cook("u", n, tmp_path)
        assert summary["reference"]["computed"] < 0.35 * COOK_REF
        assert summary["pressure_oscillation"] > 1.0


@pytest.mark.parametrize("form", MIXED)
def test_ppp_removes_the_pressure_oscillation(form, tmp_path):
    """Cell-jump indicator of the mean stress (Cook, 32 per side): 0.06-0.10 with PPP,
    1.5 without (stabilization = 0; the unstabilised P1-P1 pair is not inf-sup stable)."""
    stable = _cook(form, 32, tmp_path / "ppp")["pressure_oscillation"]
    unstable = _cook(form, 32, tmp_path / "none", "stabilization=0")["pressure_oscillation"]
    assert stable < 0.2
    assert unstable > 1.0
    assert unstable > 8 * stable


@pytest.mark.parametrize("form", MIXED)
@pytest.mark.parametrize("analysis", ["plane_strain", "axisymmetric"])
def test_tresca_block_limit_with_every_form(form, analysis, tmp_path):
    """The Tresca block reaches its analytic limit stress with each mixed form (1e-3)."""
    result = run_case(
        "verification/plastic_block",
        tmp_path,
        [f"formulation={form}", f"analysis={analysis}", "output.fields_every=0"],
    )
    assert result.exit_code == 0
    assert result.summary["reference"]["relative_error"] <= 1e-3
    assert result.summary["newton_iterations_per_step"] <= 3


def _prandtl(form, h, tmp_path):
    sets = [f"formulation={form}", f"mesh.size_near={h}", f"mesh.size={8 * h}"]
    result = run_case("verification/prandtl", tmp_path / f"{form}_{h}", sets)
    assert result.exit_code == 0
    return result.summary["reference"]["computed"]


def test_prandtl_coarse_mixed_against_u(tmp_path):
    """h = B/8: mixed forms within 15 % of 2 + pi (5.84 measured), ``u`` overshoots by > 40 %."""
    prandtl = 2.0 + math.pi
    mixed = {form: _prandtl(form, 0.125, tmp_path) for form in ("u-J", "u-J-p")}
    locked = _prandtl("u", 0.125, tmp_path)
    for value in mixed.values():
        assert 1.0 < value / prandtl < 1.15, mixed
    assert locked / prandtl > 1.4, locked


@pytest.mark.slow
def test_prandtl_refinement_and_richardson(tmp_path):
    """u-J at h = B/8, B/16, B/32: first order (observed 0.84) and the Richardson estimate
    within 1.5 % of 2 + pi (5.157 measured)."""
    values = [_prandtl("u-J", h, tmp_path) for h in (0.125, 0.0625, 0.03125)]
    d1, d2 = values[0] - values[1], values[1] - values[2]
    order = math.log(d1 / d2, 2)
    assert 0.5 < order < 1.5, values
    estimate = values[2] - d2 / (d1 / d2 - 1.0)
    assert abs(estimate - (2.0 + math.pi)) / (2.0 + math.pi) < 0.015, (values, estimate)


@pytest.mark.mpi
def test_cook_two_ranks_match_serial(tmp_path):
    """u-J-p Cook on 2 ranks: the same tip displacement to 1e3 x the residual tolerance."""
    import json

    for np_ in (1, 2):
        res = gpfem("run", "verification/cook", "--out", str(tmp_path / str(np_)),
                    "--set", "mesh.divisions=24", np=np_)  # fmt: skip
        assert res.returncode == 0, res.stderr
    s1, s2 = (json.loads((tmp_path / str(k) / "summary.json").read_text()) for k in (1, 2))
    a, b = s1["reference"]["computed"], s2["reference"]["computed"]
    assert abs(a - b) <= 1e3 * SolverSpec().atol * abs(a)
    assert s2["ranks"] == 2


@pytest.mark.mpi
def test_prandtl_two_ranks_match_serial(tmp_path):
    """Coarse u-J Prandtl (gmsh mesh built on rank 0, distributed): q/Su to 1e-6."""
    import json

    sets = ["--set", "mesh.size_near=0.125", "--set", "mesh.size=1.0"]
    for np_ in (1, 2):
        res = gpfem("run", "verification/prandtl", "--out", str(tmp_path / str(np_)), *sets,
                    np=np_)  # fmt: skip
        assert res.returncode == 0, res.stderr
    s1, s2 = (json.loads((tmp_path / str(k) / "summary.json").read_text()) for k in (1, 2))
    a, b = s1["reference"]["computed"], s2["reference"]["computed"]
    assert abs(a - b) <= 1e-6 * abs(a), (a, b)


@pytest.mark.parametrize("form", MIXED)
def test_every_material_with_every_form(form, tmp_path):
    """Von Mises (axisymmetric block limit) and Cam clay (critical state) with each mixed form."""
    vm = run_case("verification/plastic_block", tmp_path / "vm",
                  [f"formulation={form}", "material.model=von_mises", "analysis=axisymmetric",
                   "output.fields_every=0"])  # fmt: skip
    assert vm.summary["reference"]["relative_error"] <= 1e-3
    mcc = run_case("verification/cam_clay_block", tmp_path / "mcc",
                   [f"formulation={form}", "output.fields_every=0"])  # fmt: skip
    assert mcc.summary["reference"]["relative_error"] <= 1e-4
