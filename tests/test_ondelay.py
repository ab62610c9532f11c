"""The alarms' on-delay rule (tankctl/core/ondelay.py): its scalar form (the runtime's
alarms) and array form (the batch's HH trip) fire on the same samples."""

from __future__ import annotations

import numpy as np
import pytest

from tankctl.core.ondelay import OnDelay, OnDelayArray


@pytest.mark.parametrize("delay_s", [0.0, 0.3, 0.5, 2.0])
def test_array_form_fires_where_the_scalar_form_does(delay_s: float) -> None:
    rng = np.random.default_rng(7)
    n, steps = 16, 400
    # Runs of held / not held of random lengths, so delays are reached and broken.
    holds = rng.random((steps, n)) < 0.9
    scalar = [OnDelay(delay_s) for _ in range(n)]
    array = OnDelayArray(n, delay_s)
    t_s = 0.0
    fired_any = 0
    for k in range(steps):
        t_s += 0.1  # a sum of periods, as the runtime's clock is
        got = array.update(holds[k], t_s)
        want = np.array([d.update(bool(h), t_s) for d, h in zip(scalar, holds[k], strict=True)])
        assert np.array_equal(got, want), k
        fired_any += int(want.sum())
    assert fired_any > 0


def test_a_delay_of_whole_samples_fires_despite_rounding() -> None:
    d = OnDelay(0.5)
    t_s = 9.8
    times = [t_s]
    for _ in range(5):
        t_s += 0.1
        times.append(t_s)
    assert times[-1] - times[0] < 0.5  # 10.3 − 9.8 in floats falls short of 0.5
    assert [d.update(True, t) for t in times] == [False] * 5 + [True]
    a = OnDelayArray(1, 0.5)
    assert [bool(a.update(np.array([True]), t)[0]) for t in times] == [False] * 5 + [True]


def test_a_break_restarts_the_count() -> None:
    d = OnDelay(0.3)
    seq = [(True, 0.0), (True, 0.2), (False, 0.3), (True, 0.4), (True, 0.6), (True, 0.7)]
    assert [d.update(h, t) for h, t in seq] == [False, False, False, False, False, True]
    d.reset()
    assert d.since_s is None
