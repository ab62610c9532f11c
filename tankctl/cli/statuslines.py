"""The plain status lines of a real-time run, printed by the log writer process.

Kept light on purpose (no runtime, no numpy): the writer is a fresh interpreter that
unpickles ``StatusLines`` before its first drain, and what it imports is start-up
time before the loop's first cycle (``tankctl run`` waits for the writer).
"""

from __future__ import annotations

import math
from typing import Any

from tankctl.log.schema import SAMPLE_FIELDS, Stats
from tankctl.log.writerprocess import CommandSink, Drained

P99_MIN_SAMPLES = 100
"""A p99 needs about this many samples to differ from the max: below it (a 1 s stats
window at 10 Hz has 10) only p50 and max are shown."""


def _duration_us(us: float) -> str:
    return f"{us:.0f} µs" if abs(us) < 10_000 else f"{us / 1000:.1f} ms"


def lateness_text(stats: Any, speed: float) -> str:
    """Lateness of the last stats window, saying which clock it is measured on: the
    run's (at --speed 10 a 1 ms wall-clock delay is 10 ms of run time)."""
    p = stats.lateness_us
    if stats.samples >= P99_MIN_SAMPLES and p.p99 is not None:
        text = f"late p50/p99/max {p.p50:.0f}/{p.p99:.0f}/{p.max:.0f} µs"
    else:
        text = f"late p50/max {p.p50:.0f}/{p.max:.0f} µs"
    window = f"{stats.window_s:.0f} s"
    if speed == 1.0:
        return f"{text} ({window})"
    if math.isinf(speed):
        return f"{text} of virtual time (lock-step)"
    return f"{text} of run time ({window}; max {_duration_us(p.max / speed)} of wall time)"


def format_status(
    sample: tuple[Any, ...], stats: Stats | None, misses: int, dropped: int, speed: float = 1.0
) -> str:
    row = dict(zip(SAMPLE_FIELDS, sample, strict=True))
    if stats is not None and stats.lateness_us.max is not None:
        late = lateness_text(stats, speed)
    else:
        late = f"late {row['lateness_us']:.0f} µs"
    return (
        f"t={row['t_s']:8.1f} s  level {row['level_pct']:6.2f} %  "
        f"sp {row['setpoint_pct']:6.2f} %  u {row['u_v']:5.3f} V  "
        f"{row['mode']:<7} {row['controller']:<5} {late}  misses {misses}  "
        f"dropped {dropped}"
    )


_T_S = SAMPLE_FIELDS.index("t_s")


class StatusLines:
    """The status lines printed by the log writer process (a ``log.writerprocess.
    WriterView``), from what it drains: about once every ``interval_s``, nothing of it
    in the loop's process."""

    def __init__(self, interval_s: float, speed: float = 1.0) -> None:
        self.interval_s = interval_s
        self.speed = speed
        self._next_s: float | None = None

    def begin(self, commands: CommandSink) -> int | None:
        return None

    def on_input(self) -> bool:
        return False

    def drained(self, drained: Drained) -> None:
        if not drained.samples:
            return
        # On the run's clock (its time over the speed: wall time in a real-time run), so
        # the lines come at 1, 2, 3 … s of the run however late the writer started.
        now = drained.samples[-1][_T_S] / self.speed
        if self._next_s is None:
            self._next_s = self.interval_s
        if now >= self._next_s:
            self._next_s = (math.floor(now / self.interval_s) + 1) * self.interval_s
            line = format_status(
                drained.samples[-1], drained.stats, drained.misses, drained.dropped, self.speed
            )
            print(line, flush=True)

    def end(self) -> None:
        """Nothing to undo."""

    def start(self) -> None:
        """The writer process prints from the start."""

    def stop(self) -> None:
        """It stops when the loop has closed the log."""
