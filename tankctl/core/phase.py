"""Where the loop is in its period, shared by the loop and the threads that work beside it."""

from __future__ import annotations

import time

from tankctl.core.units import s_to_ns


class LoopPhase:
    """Where the loop is in its period, so helper threads (log writer, console) can do
    their GIL-holding work right after a cycle instead of across the next deadline.

    A cycle runs from its deadline for some tens of µs, then the loop sleeps and spins
    the last ``DEFAULT_SPIN_NS`` before the next one. The quiet window starts a quarter
    period after each deadline.
    """

    def __init__(self) -> None:
        self.origin_ns: int | None = None
        self.period_ns = 0

    def lock(self, origin_ns: int, period_ns: int) -> None:
        """Called by the loop at its start (real-time clock only: perf_counter_ns axis)."""
        self.period_ns = period_ns
        self.origin_ns = origin_ns

    def delay_s(self, min_delay_s: float) -> float:
        """Seconds to wait: at least ``min_delay_s``, ending at the next quiet window."""
        origin, period = self.origin_ns, self.period_ns
        if origin is None or period <= 0:
            return min_delay_s
        now = time.perf_counter_ns()
        offset = period // 4
        earliest = now + s_to_ns(min_delay_s)
        n = -(-(earliest - origin - offset) // period)  # ceiling division
        return max(0.0, (origin + n * period + offset - now) / 1e9)
