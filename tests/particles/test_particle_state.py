"""ParticleState: the named fields a remesh, a checkpoint and a resume carry (arrays only)."""

from __future__ import annotations

import numpy as np
import pytest

from gpfem_fenicsx.particles import GaussField, NodalField, ParticleState
from gpfem_fenicsx.particles.bodies import body_rules, typical_penetration


def a_state(n=5, m=3, q=2, checkpoint=False):
    rng = np.random.default_rng(1)
    extra = {}
    if checkpoint:
        extra = {"plastic_baseline": rng.random((m, q)),
                 "imbalance": (NodalField("displacement", rng.random((n, 2))),)}  # fmt: skip
    return ParticleState(
        reference=rng.random((n, 2)),
        total_displacement=rng.random((n, 2)),
        initial_size=rng.random(n),
        unknowns=(NodalField("pore_pressure", rng.random((n, 1))),),
        last_increment=(NodalField("displacement", rng.random((n, 2))),
                        NodalField("pore_pressure", rng.random((n, 1)))),
        contact_slip=(rng.random(n), rng.random(n)),
        material=(GaussField("elastic_left_cauchy_green", 1 + rng.random((m, q, 4)), "tensor"),
                  GaussField("plastic_multiplier", rng.random((m, q, 1)))),
        kinematic=(GaussField("volume_ratio", 1 + rng.random((m, q, 1)), "positive"),),
        **extra,
    )  # fmt: skip


def test_every_array_is_mapped_by_the_rule_of_its_kind():
    """map_nodes reaches every per-particle array and no other; map_cells the per-cell ones."""
    state = a_state(checkpoint=True)
    nodes, cells = state.node_arrays(), state.cell_arrays()
    assert len(nodes) == 2 + 1 + 1 + 2 + 2 + 1 and len(cells) == 3 + 1
    assert all(a.shape[0] == 5 for a in nodes) and all(a.shape[0] == 3 for a in cells)
    reversed_nodes = state.map_nodes(lambda a: a[::-1])
    for before, after in zip(nodes, reversed_nodes.node_arrays()):
        np.testing.assert_array_equal(after, before[::-1])
    for before, after in zip(cells, reversed_nodes.cell_arrays()):
        assert after is before
    assert reversed_nodes.material[0].kind == "tensor"
    np.testing.assert_array_equal(reversed_nodes.unknown("pore_pressure"),
                                  state.unknown("pore_pressure")[::-1])  # fmt: skip


def test_a_gathered_state_is_the_parts_in_the_given_order():
    state = a_state()
    first = state.map_nodes(lambda a: a[:2]).map_cells(lambda a: a[:1])
    second = state.map_nodes(lambda a: a[2:]).map_cells(lambda a: a[1:])
    node_order, cell_order = np.array([3, 4, 0, 1, 2]), np.array([2, 0, 1])
    joined = ParticleState.concatenate([second, first], node_order, cell_order)
    np.testing.assert_array_equal(joined.reference, state.reference)
    np.testing.assert_array_equal(joined.history("material", "plastic_multiplier"),
                                  state.history("material", "plastic_multiplier"))  # fmt: skip


def test_the_checkpoint_file_form_reads_back_and_refuses_a_foreign_array():
    state = a_state(checkpoint=True)
    back = ParticleState.from_npz(state.to_npz())
    assert [a.tobytes() for a in back.node_arrays()] == [a.tobytes() for a in state.node_arrays()]
    assert [a.tobytes() for a in back.cell_arrays()] == [a.tobytes() for a in state.cell_arrays()]
    assert [(f.name, f.kind) for f in back.material + back.kinematic] == [
        (f.name, f.kind) for f in state.material + state.kinematic]  # fmt: skip
    with pytest.raises(ValueError, match="unknown particle field 'nodal/x'"):
        ParticleState.from_npz({**state.to_npz(), "nodal/x": np.zeros(5)})
    with pytest.raises(KeyError, match="no material field 'b'"):
        state.history("material", "b")
    with pytest.raises(ValueError, match="kind of b must be one of"):
        GaussField("b", np.zeros((1, 1, 1)), "log")


class Slab:
    """A body filling y > 1 (depth y - 1), as the remesher sees it (``Bodies``)."""

    def penetration_depths(self, points):
        return (np.asarray(points).reshape(-1, 2)[:, 1] - 1.0)[None, :]

    def project_outside(self, points):
        return np.column_stack([points[:, 0], np.minimum(points[:, 1], 1.0)])

    def wrap_paths(self, starts, ends):
        return []


def test_the_contact_rules_follow_the_penetration_at_the_particles_in_contact():
    """Insertion is refused deeper than twice the 0.9 quantile of the contact penetration;
    boundary particles deeper than max(spacing / 4, 4 x that) go, interior ones at any depth."""
    depths = np.array([0.0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009,
                       0.01])  # fmt: skip
    reach = typical_penetration(depths)
    assert reach == pytest.approx(np.quantile(depths[1:], 0.9))
    points = np.array([[0.0, 1.0 + d] for d in depths] + [[0.5, 1.0 + 5 * reach],
                                                          [0.5, 1.0 + 0.001]])  # fmt: skip
    in_contact = np.r_[np.ones(11, bool), False, False]
    boundary = np.stack([np.arange(12), np.arange(1, 13)], 1)[:-1]  # the last one interior
    rules = body_rules(Slab(), points, boundary, in_contact, spacing=0.01, wrap=True)
    assert rules.wraps and not rules.unwrapped().wraps
    np.testing.assert_array_equal(rules.forbidden(np.array([[0, 1 + 1.9 * reach],
                                                            [0, 1 + 2.1 * reach]])),
                                  [False, True])  # fmt: skip
    expected = np.zeros(13, bool)
    expected[11] = True  # 5 reach deep on the boundary
    expected[12] = True  # interior, inside
    np.testing.assert_array_equal(rules.deep, expected)
    assert body_rules(Slab(), points, boundary, in_contact, 0.0, False).deep is None
    assert body_rules(None, points, boundary, in_contact, 0.01, True) == type(rules)()
