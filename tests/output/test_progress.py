"""The remaining-time estimate of the step log."""

from __future__ import annotations

import pytest

from gpfem_fenicsx.output.log import Progress, format_duration


def test_the_remaining_time_follows_the_mean_pace_since_the_start():
    """A quarter of the load in 100 s from t0 = 0: 300 s left; resumed at t0 = 0.5, a tenth
    in 60 s: 240 s left; no pace before the first step."""
    assert Progress(0.0, 1000.0).remaining(0.25, 1100.0) == pytest.approx(300.0)
    assert Progress(0.5, 0.0).remaining(0.6, 60.0) == pytest.approx(240.0)
    assert Progress(0.5, 0.0).remaining(0.5, 60.0) is None
    assert Progress(0.0, 0.0).remaining(1.0, 60.0) == 0.0


@pytest.mark.parametrize("seconds, text", [(None, "?"), (42.4, "42 s"), (89, "89 s"),
                                           (750, "12 min"), (3599, "1 h 00 min"),
                                           (3600 + 5 * 60, "1 h 05 min"),
                                           (3 * 3600 + 59.6 * 60, "4 h 00 min")])  # fmt: skip
def test_durations_read_as_a_person_would_say_them(seconds, text):
    assert format_duration(seconds) == text
