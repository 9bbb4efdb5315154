"""Load-factor stepping with automatic cut-back and regrowth."""

from __future__ import annotations


class GaveUp(RuntimeError):  # noqa: N818 - reads as the event it is
    """The step was cut ``max_cuts`` times in a row and still failed."""


class StepController:
    """March the load factor t from 0 to 1.

    A failed step is halved and retried (the caller restores the converged state); after
    ``max_cuts`` consecutive halvings, or once a step would fall below 2^-max_cuts of the
    nominal one (a run crawling on with tiny steps that converge but fail again as soon as
    they grow), :class:`GaveUp` is raised.  After two converged steps
    in a row a reduced step grows by ``growth`` again, never beyond the nominal 1/steps
    (halving forever doubles run times: dolfinx-0.11 notes).
    """

    def __init__(self, steps: int, max_cuts: int, growth: float):
        self.nominal = 1.0 / steps
        self.dt = self.nominal
        self.t = 0.0
        self.max_cuts = max_cuts
        self.growth = growth
        self.consecutive_cuts = 0
        self.total_cuts = 0
        self._streak = 0

    @property
    def done(self) -> bool:
        """True when t has reached 1."""
        return self.t >= 1.0 - 1e-12

    def next_increment(self) -> float:
        """Size of the next step, shortened to land exactly on t = 1."""
        remaining = 1.0 - self.t
        if self.dt >= remaining - 1e-9 * self.nominal:
            return remaining
        return self.dt

    def accept(self, dt: float) -> None:
        """Record a converged step of size dt."""
        self.t = min(1.0, self.t + dt)
        self.consecutive_cuts = 0
        self._streak += 1
        if self._streak >= 2 and self.dt < self.nominal:
            self.dt = min(self.nominal, self.dt * self.growth)
            self._streak = 0

    #: what ``state`` records (a checkpoint)
    _STATE = ("t", "dt", "consecutive_cuts", "total_cuts", "_streak")

    def state(self) -> dict:
        """Load factor, step size and counters (plain numbers, for a checkpoint)."""
        return {name: getattr(self, name) for name in self._STATE}

    def restore(self, state: dict) -> None:
        """Go on from a ``state`` of a controller with the same nominal step size."""
        for name in self._STATE:
            setattr(self, name, state[name])

    def restart(self) -> None:
        """Try the step again at its nominal size, the cut-backs forgotten.

        For a step whose starting state has changed (a remesh of the last converged step).
        """
        self.dt = self.nominal
        self.consecutive_cuts = 0
        self._streak = 0

    def reject(self) -> None:
        """Record a failed step: halve, or raise :class:`GaveUp`."""
        self._streak = 0
        self.consecutive_cuts += 1
        self.total_cuts += 1
        if self.consecutive_cuts > self.max_cuts:
            raise GaveUp(f"step failed after {self.max_cuts} cut-backs at t = {self.t:.6g}")
        self.dt = 0.5 * self.next_increment()
        if self.dt < self.nominal * 0.5**self.max_cuts:
            raise GaveUp(f"the step fell below 2^-{self.max_cuts} of the nominal one at "
                         f"t = {self.t:.6g}")  # fmt: skip
