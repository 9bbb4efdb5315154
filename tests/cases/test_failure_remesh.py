"""A step that fails at the smallest step size is tried again once on a remeshed state.

The prescribed rough footing at B/16 stopped at z/B = 0.43: Newton found no descent at any
step size beside the corner, where a sliver (11 degrees, above the distortion trigger) had to
be squashed.  ``Driver.remesh_after_failure`` remeshes the last converged state and tries the
step again from its nominal size; without remeshing the run still gives up.
"""

from __future__ import annotations

import dataclasses

import pytest

from tests.cases.test_checkpoint import FOOTING
from tests.conftest import run_case


def _failing_until_remeshed(monkeypatch, at_step: int) -> dict:
    """Every solve of step ``at_step`` fails until the driver has built a new epoch."""
    from gpfem_fenicsx import simulation

    seen = {"epoch": None, "failures": 0}
    solve, solve_step = simulation._solve, simulation.Driver.solve_step

    def patched_step(driver):
        if driver.step + 1 == at_step and seen["epoch"] is None:
            seen["epoch"] = driver.epoch
        return solve_step(driver)

    def patched_solve(solver, contact, case, scene, *args, **kwargs):
        report = solve(solver, contact, case, scene, *args, **kwargs)
        epoch = seen["epoch"]
        if epoch is not None and epoch.scene is scene:  # still the mesh of the failing step
            seen["failures"] += 1
            return dataclasses.replace(report, converged=False, reason_name="FORCED")
        return report

    monkeypatch.setattr(simulation.Driver, "solve_step", patched_step)
    monkeypatch.setattr(simulation, "_solve", patched_solve)
    return seen


def test_a_step_failing_at_the_smallest_size_is_retried_on_a_remeshed_state(tmp_path, monkeypatch):
    straight = run_case("strip_footing", tmp_path / "a", FOOTING)
    with monkeypatch.context() as patch:
        seen = _failing_until_remeshed(patch, at_step=6)
        retried = run_case("strip_footing", tmp_path / "b", FOOTING)
    assert retried.exit_code == 0, retried.summary["message"]
    assert seen["failures"] >= 2  # cut back, then remeshed
    assert retried.summary["remeshes"] == straight.summary["remeshes"] + 1
    rows = retried.history
    assert [r["step"] for r in rows] == list(range(1, len(rows) + 1))
    assert rows[-1]["load_factor"] == pytest.approx(1.0)
    assert rows[5]["remeshed"] == 1 and rows[5]["remesh_imbalance"] > 0.0
    # the same answer within what a remesh changes (its transfer): 2 %
    a, b = straight.history[-1]["reaction_footing_y"], rows[-1]["reaction_footing_y"]
    assert b == pytest.approx(a, rel=0.02)


def test_without_remeshing_a_failing_step_still_gives_up(tmp_path, monkeypatch):
    with monkeypatch.context() as patch:
        _failing_until_remeshed(patch, at_step=3)
        result = run_case("strip_footing", tmp_path, [*FOOTING, "remeshing.enabled=false"])
    assert result.exit_code == 3 and result.summary["status"] == "gave_up"
    assert result.summary["steps"] == 2


@pytest.mark.slow
def test_prescribed_rough_footing_at_b16_reaches_z_over_b_1(tmp_path):
    """The run of this module's docstring: it now reaches z/B = 1 (with 4 remeshes after a
    failed step), and its Nc lies within 5 % of the published band (6.73, Kardani et al's
    EALE, to 7.16, G-PFEM)."""
    result = run_case("strip_footing", tmp_path, [
        "mesh.size_near=0.0625", "remeshing.min_size=0.0625", "parameters.footing=prescribed",
        "output.plots=false", "output.fields_every=0"])  # fmt: skip
    assert result.exit_code == 0, result.summary["message"]
    assert 0.95 * 6.73 <= result.summary["bearing_factor"] <= 1.05 * 7.16
