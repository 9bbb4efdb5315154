"""The typed driver state that a checkpoint's run.json serialises."""

import json

import pytest

from gpfem_fenicsx.run_state import ManagerCounters, RunState, StepperState


def a_state(manager=True) -> RunState:
    return RunState(
        run_id="abc", step=12, load_factor=0.12, stepping=StepperState(0.12, 0.01, 0, 3, 2),
        newton_iterations=40, solve_time=1.5, remeshes=3, remesh_time=0.2,
        imbalances=(1e-4, 2e-4, 3e-4), predictor_dt=0.01, relaxation=(0.1, 0.04),
        body_offsets=((0.0, -0.12),),
        particle_manager=ManagerCounters(3, 12, 0.12, 14.2, 0.7, 0.2) if manager else None,
        boundary_ids={"left": 1, "footing": 5}, initial_nodes=300, initial_cells=542,
        setup_time=0.5, wall_time=4.0, nodes_in_cloud=320,
    )  # fmt: skip


@pytest.mark.parametrize("manager", [True, False])
def test_the_json_reads_back_as_the_same_state(manager):
    state = a_state(manager)
    text = json.dumps(state.to_json())
    assert RunState.from_json(json.loads(text)) == state


@pytest.mark.parametrize(("edit", "named"), [
    (lambda d: d.pop("step"), "lacks step"),
    (lambda d: d.update(step="12"), "step: expected an integer"),
    (lambda d: d.update(load_factor=float("nan")), "load_factor: expected a finite number"),
    (lambda d: d["stepping"].pop("dt"), "stepping"),
    (lambda d: d.update(relaxation=[0.1]), "relaxation: expected 2 numbers"),
    (lambda d: d["particle_manager"].update(count=1.5), "count: expected an integer"),
    (lambda d: d.update(boundary_ids={"left": "1"}), "boundary_ids"),
    (lambda d: d.update(run_id=""), "run_id"),
])  # fmt: skip
def test_a_hand_edited_field_is_named(edit, named):
    data = a_state().to_json()
    edit(data)
    with pytest.raises(ValueError, match=named):
        RunState.from_json(data)
