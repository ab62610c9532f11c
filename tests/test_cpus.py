"""Which CPU the real-time loop takes and which its helper processes get."""

from __future__ import annotations

from tankctl.core.cpus import helper_cpus, loop_cpu


def test_the_loop_takes_the_highest_cpu_and_helpers_the_rest() -> None:
    assert loop_cpu({0, 1, 3}) == 3
    assert helper_cpus({0, 1, 3}) == {0, 1}
    assert helper_cpus({2}) is None  # one CPU: nothing to keep apart
