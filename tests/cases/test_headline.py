"""The deep footing's stored headline results (``references/headline.json``, 1 % on Nc).

The contact footing (the default) and the benchmark's prescribed base, rough and smooth, at
the x-coarse default resolution to z/B = 1.  The CPT, sampler, Terzaghi and Mandel headline
checks run inside those cases' own tests, on the same runs.  The README's table of these
numbers is generated from the stored file.
"""

import numpy as np
import pytest

from gpfem_fenicsx.bench import references
from tests.conftest import assert_headline, run_case


@pytest.mark.parametrize("key", references.FOOTINGS)
def test_footing_bearing_factor_is_the_stored_reference(key, tmp_path):
    """Nc within 1 % of the stored values; and the prescribed base where it belongs at z/B =
    1 after 24 remeshes: rough, every particle on the base level (y = 5 B - z) carries
    u = (0, -z) exactly; smooth, every particle there is under the footing (x <= B/2)."""
    run = references.RUNS[key]
    result = run_case(run.case, tmp_path, list(run.overrides))
    assert result.exit_code == 0, result.summary["message"]
    assert_headline(key, result)
    if key == "footing_contact_smooth":
        assert_soil_follows_the_footing(np.load(tmp_path / "final_state.npz"))
        return
    state = np.load(tmp_path / "final_state.npz")
    points, u = state["points"], state["points"] - state["reference"]
    base = np.abs(points[:, 1] - 4.0) < 1e-9
    if key == "footing_prescribed_rough":  # the 5 particles that started under it, at least
        assert base.sum() >= 5
        assert np.abs(u[base] - [0.0, -1.0]).max() < 1e-12
    else:  # at B/8 the held base narrows as particles slide out (3 left at z/B = 1)
        assert base.sum() >= 2
        assert points[base, 0].max() <= 0.5


def assert_soil_follows_the_footing(state) -> None:
    """No soil boundary edge within B/2 of the footing's corner at z/B = 1 is longer than
    3 x the refinement size (B/8 here: the remesher splits edges longer than 2 h_t).

    An edge whose chord crossed the footing was not split: it stretched with the soil from
    the particle at the corner to the heave (0.92 m at B/8), and the soil hanging from that
    particle carried 40 % of the load.
    """
    points, cells = state["points"], state["cells"]
    edges = np.concatenate([cells[:, [0, 1]], cells[:, [1, 2]], cells[:, [2, 0]]])
    directed = set(map(tuple, edges))
    boundary = np.array([e for e in edges if (e[1], e[0]) not in directed])
    corner = np.array([0.5 + 1.0 / 64.0, 4.0])
    ends = points[boundary]
    near = np.linalg.norm(ends - corner, axis=2).min(axis=1) < 0.5
    length = np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1)
    assert near.any()
    assert length[near].max() <= 3 * 0.125, ends[near][np.argmax(length[near])]


def test_every_headline_run_has_a_stored_value_and_tolerance():
    stored = references.stored()
    for run in references.HEADLINE_RUNS:
        entry = stored[run.key]
        assert entry["case"] == run.case and entry["overrides"] == list(run.overrides)
        for q in run.quantities:
            assert entry[q.name]["tolerance"] == q.tolerance
            assert isinstance(entry[q.name]["value"], float)


def test_a_moved_result_is_reported():
    """The comparison is not vacuous: a 2 % change of a stored Nc is a deviation, 0.5 % not."""
    key = "footing_prescribed_rough"
    stored = references.stored()[key]
    name = "Nc(z/B=1)"
    value = stored[name]["value"]
    assert references.deviations(key, {name: value * 1.005}) == []
    moved = references.deviations(key, {name: value * 1.02})
    assert len(moved) == 1 and name in moved[0]
