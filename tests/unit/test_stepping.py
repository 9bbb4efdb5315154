import pytest

from gpfem_fenicsx.solver.stepping import GaveUp, StepController


def test_reaches_one_exactly_with_nominal_steps():
    s = StepController(steps=3, max_cuts=2, growth=2.0)
    n = 0
    while not s.done:
        s.accept(s.next_increment())
        n += 1
    assert n == 3 and s.t == pytest.approx(1.0, abs=1e-15)


def test_cut_then_grow_back_to_nominal():
    s = StepController(steps=4, max_cuts=5, growth=2.0)
    s.reject()
    assert s.next_increment() == pytest.approx(0.125)
    s.accept(s.next_increment())
    s.accept(s.next_increment())
    assert s.next_increment() == pytest.approx(0.25)  # grown back after two successes
    assert s.t == pytest.approx(0.25)


def test_gives_up_after_max_cuts():
    s = StepController(steps=1, max_cuts=3, growth=2.0)
    for _ in range(3):
        s.reject()
    assert s.next_increment() == pytest.approx(0.125)
    with pytest.raises(GaveUp):
        s.reject()


def test_crawling_with_tiny_steps_gives_up():
    """Cut, converge twice at the small size, grow, fail again: the step shrinks each cycle
    until it drops below 2^-max_cuts of the nominal one, then GaveUp."""
    c = StepController(steps=10, max_cuts=4, growth=2.0)
    with pytest.raises(GaveUp):
        for _ in range(100):
            c.reject()
            c.reject()
            dt = c.next_increment()
            c.accept(dt)
