"""The per-block Newton test (``solver.convergence``): scale-free, round-off aware."""

from gpfem_fenicsx.compat import MPI, dolfinx  # noqa: F401  (import guard first)

import numpy as np
import pytest

from gpfem_fenicsx.solver.convergence import EPS, BlockConvergence

BLOCKS = {"displacement": np.arange(0, 6), "pore_pressure": np.arange(6, 9)}


def _test(scale: float, atol: float = 1e-10, rtol: float = 1e-9) -> BlockConvergence:
    """Terms of magnitude `scale` in the displacement rows, scale * 1e-3 in the flow rows."""
    terms = np.concatenate([np.full(6, scale), np.full(3, 1e-3 * scale)])
    return BlockConvergence(BLOCKS, rtol, atol, 1e-14, 25, MPI.COMM_SELF,
                            magnitudes=lambda: terms.copy())  # fmt: skip


def _residual(u: float, w: float, scale: float) -> np.ndarray:
    return np.concatenate([np.full(6, u * scale), np.full(3, w * 1e-3 * scale)])


@pytest.mark.parametrize("scale", [1e-6, 1.0, 1e9])
def test_the_verdicts_do_not_depend_on_the_unit_system(scale):
    """The same relative residuals give the same verdicts at any force unit or domain size
    (the old absolute tolerance E L accepted a 1000 m slice's first residual unsolved)."""
    test = _test(scale)
    assert not test.check(_residual(1e-3, 1e-3, scale), 0).met  # a load step: iterate
    assert not test.check(_residual(1e-9, 1e-12, scale), 1).met  # displacement not there yet
    assert not test.check(_residual(1e-12, 1e-9, scale), 2).met  # the flow block lags
    check = test.check(_residual(1e-12, 1e-12, scale), 3)
    assert check.met
    assert check.relative == pytest.approx(1e-12, rel=1e-9)


def test_no_update_is_accepted_above_round_off():
    """Iteration 0 is accepted only within 100 eps of the block scale; after one update the
    tolerance is atol S."""
    test = _test(1.0)
    assert not test.check(_residual(1e-12, 0.0, 1.0), 0).met  # below atol, but no update
    assert test.check(_residual(10 * EPS, 10 * EPS, 1.0), 0).met  # round-off: nothing to do
    test.check(_residual(1.0, 1.0, 1.0), 0)
    assert test.check(_residual(1e-12, 0.0, 1.0), 1).met


def test_a_block_stagnating_at_its_round_off_floor_is_converged():
    """A residual at 50 eps of its scale (round-off) meets the test even with atol = 0 and
    rtol = 0; at 1e-6 of it (above the floor) it does not."""
    test = _test(1.0, atol=0.0, rtol=0.0)
    test.check(_residual(1.0, 1.0, 1.0), 0)
    assert test.check(_residual(50 * EPS, 50 * EPS, 1.0), 5).met
    assert not test.check(_residual(1e-6, 50 * EPS, 1.0), 5).met


def test_state_precision_raises_the_floor():
    """The floor also holds eps | |K| w |: a stiff block is converged at eps K w, not eps S."""
    test = _test(1.0, atol=0.0, rtol=0.0)
    test.check(_residual(1.0, 1.0, 1.0), 0)
    test.state_floor = np.array([1e6, 0.0])
    assert test.check(_residual(1e-9, 50 * EPS, 1.0), 3).met
    assert not test.check(_residual(1e-7, 50 * EPS, 1.0), 3).met


def test_a_block_at_its_round_off_floor_is_left_out_of_the_displayed_ratio():
    """A constraint block whose terms cancel has |R_b| ~ S_b ~ eps: its ratio (about 1) says
    nothing about convergence, so |R|/S is that of the blocks above their floor."""
    test = _test(1.0)
    residual = _residual(1e-12, 0.0, 1.0)
    residual[6:] = 1e-20  # the flow rows at round-off of their (tiny) terms
    terms = np.concatenate([np.full(6, 1.0), np.full(3, 1e-20)])
    test.magnitudes = lambda: terms.copy()
    test.state_floor = np.array([0.0, 1e-3])  # |K| w of each block (``observe_jacobian``)
    test.check(np.ones(9), 0)
    check = test.check(residual, 1)
    assert check.met and not check.at_round_off
    assert check.relative == pytest.approx(1e-12, rel=1e-9)
    at_floor = test.check(np.concatenate([np.full(6, 1e-15), np.full(3, 1e-20)]), 2)
    assert at_floor.at_round_off and at_floor.relative == 0.0
