"""Clocks the loop sleeps through (docs/architecture.md, "The cycle").

All times are integer nanoseconds on the clock's own monotonic axis. Deadlines
are ``start + k·period`` and are computed by the loop, never accumulated, so
they cannot drift.

- ``RealTimeClock``: ``perf_counter_ns`` (CLOCK_MONOTONIC on Linux; on Windows
  it is the high-resolution counter, where ``monotonic`` ticks at ~15 ms).
  Sleeps to ``spin_ns`` before the deadline, then spins: the VM's wake-ups are
  late by 0.3–3 ms, a short spin absorbs most of it.
- ``ScaledClock``: time runs ``speed`` times faster than real time.
- ``VirtualClock``: lock-step; sleeping jumps straight to the deadline.
"""

from __future__ import annotations

import time
from typing import Protocol

DEFAULT_SPIN_NS = 500_000


class Clock(Protocol):
    realtime: bool
    """True when deadlines are tied to the wall (drops possible, no back-pressure)."""

    def now_ns(self) -> int: ...

    def sleep_until(self, deadline_ns: int) -> None: ...

    def spend(self, duration_ns: int) -> None:
        """Let ``duration_ns`` of this clock's time pass (a slow device, a simulated delay)."""


def _sleep_until_real(deadline_ns: int, spin_ns: int) -> None:
    now = time.perf_counter_ns()
    remaining = deadline_ns - now
    if remaining > spin_ns:
        time.sleep((remaining - spin_ns) / 1e9)
    while time.perf_counter_ns() < deadline_ns:
        pass


class RealTimeClock:
    realtime = True

    def __init__(self, spin_ns: int = DEFAULT_SPIN_NS):
        self.spin_ns = spin_ns

    def now_ns(self) -> int:
        return time.perf_counter_ns()

    def sleep_until(self, deadline_ns: int) -> None:
        _sleep_until_real(deadline_ns, self.spin_ns)

    def spend(self, duration_ns: int) -> None:
        time.sleep(duration_ns / 1e9)


class ScaledClock:
    realtime = True

    def __init__(self, speed: float, spin_ns: int = DEFAULT_SPIN_NS):
        if not speed > 0:
            raise ValueError("speed must be > 0")
        self.speed = speed
        self.spin_ns = spin_ns
        self._real0 = time.perf_counter_ns()

    def now_ns(self) -> int:
        return round((time.perf_counter_ns() - self._real0) * self.speed)

    def sleep_until(self, deadline_ns: int) -> None:
        _sleep_until_real(self._real0 + round(deadline_ns / self.speed), self.spin_ns)

    def spend(self, duration_ns: int) -> None:
        time.sleep(duration_ns / self.speed / 1e9)


class VirtualClock:
    realtime = False

    def __init__(self, start_ns: int = 0):
        self._now = start_ns

    def now_ns(self) -> int:
        return self._now

    def sleep_until(self, deadline_ns: int) -> None:
        if deadline_ns > self._now:
            self._now = deadline_ns

    def spend(self, duration_ns: int) -> None:
        self._now += duration_ns


def make_clock(speed: float) -> Clock:
    if speed == float("inf"):
        return VirtualClock()
    if speed == 1.0:
        return RealTimeClock()
    return ScaledClock(speed)
