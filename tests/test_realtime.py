"""--realtime settings are applied to the calling thread and always undone."""

from __future__ import annotations

import gc
import os

import pytest

from tankctl.runtime import realtime


def test_without_realtime_only_freezes_and_restores_gc() -> None:
    assert gc.isenabled()
    state = realtime.enter(False)
    assert state.notes == [] and gc.isenabled()
    realtime.leave(state)
    assert gc.isenabled() and gc.get_freeze_count() == 0


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity"), reason="Linux scheduling API")
def test_realtime_is_applied_or_reported_then_undone() -> None:
    policy = os.sched_getscheduler(0)
    affinity = os.sched_getaffinity(0)
    state = realtime.enter(True)
    try:
        assert not gc.isenabled()
        text = " ".join(state.notes)
        assert "SCHED_FIFO" in text  # applied, or refused with a reason
        if "priority" in text and "not permitted" not in text:
            assert os.sched_getscheduler(0) == os.SCHED_FIFO
    finally:
        realtime.leave(state)
    assert gc.isenabled()
    assert os.sched_getscheduler(0) == policy
    assert os.sched_getaffinity(0) == affinity


def test_loop_phase_waits_for_the_quiet_window() -> None:
    import time

    from tankctl.core.phase import LoopPhase

    phase = LoopPhase()
    assert phase.delay_s(0.02) == 0.02  # not locked: plain interval
    period = 10_000_000
    origin = time.perf_counter_ns()
    phase.lock(origin, period)
    d = phase.delay_s(0.02)
    wake = time.perf_counter_ns() + round(d * 1e9)
    assert 0.02 <= d <= 0.02 + period / 1e9 + 1e-3
    offset = (wake - origin) % period
    assert abs(offset - period // 4) < 200_000  # a quarter period after a deadline
