"""The operator console fed from the log writer process (docs/performance-process-model.md).

In a real-time ``tankctl run`` (every OS) the console's jobs run outside the loop's
process: the log writer builds snapshots from what it drained and sends them to the
view process (``console.view``) it starts, which draws them and reads the keys
(``console.viewkeys``: commands into the command ring). The loop's process keeps
no console thread: it only puts the keyboard in cbreak mode and back
(``LoopSide``), one system call each.

What a snapshot shows comes from what the writer drained: the newest sample,
the events, the stats it computed, the file's size; the operator's target, the
manual output and the active alarms from the header (the loop's ``share``, on
every change). Frames go 4 times a second; the view redraws at once after a key.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from tankctl.console.snapshot import Snapshot, Static, compose, trend_point
from tankctl.console.terminal import KeyReader
from tankctl.console.trend import TrendBuffer
from tankctl.console.view import Point, ViewProcess, update_message
from tankctl.log.schema import SAMPLE_INDEX, Event
from tankctl.log.writerprocess import CommandSink, Drained

if TYPE_CHECKING:
    from tankctl.config import GainSet
    from tankctl.console.viewkeys import KeysSpec

MAX_HZ = 10.0
"""Frames a second at most."""
SAMPLE_HZ = 20.0
"""Trend points a second of wall time (the newest sample of a drain, at most this often)."""
_MODE = SAMPLE_INDEX["mode"]
_LAW = SAMPLE_INDEX["controller"]


class WriterConsole:
    """A ``log.writerprocess.WriterView``: snapshots in the writer process; the keys are
    read by the view process it starts (``console.viewkeys``)."""

    def __init__(
        self,
        static: Static,
        gains: GainSet,
        *,
        keys: KeysSpec | None,
        refresh_hz: float = 4.0,
        view: ViewProcess | None = None,
        now: Callable[[], float] = time.monotonic,
    ) -> None:
        self.static = static
        self.gains = gains
        self.keys = keys
        self.refresh_hz = min(refresh_hz, MAX_HZ)
        self.view = view or ViewProcess()
        self.now = now
        self.trend = TrendBuffer()
        """Kept empty here: the view process has the trend (it gets the points)."""
        self.events: deque[Event] = deque(maxlen=200)
        self.frames = 0
        self._state: Drained | None = None
        self._sample: tuple[Any, ...] | None = None
        self._points: list[Point] = []
        self._last_frame_s = -math.inf
        self._last_point_s = -math.inf

    # --- WriterView --------------------------------------------------------------------------

    def begin(self, commands: CommandSink) -> int | None:
        self.view.start(self.static, self.keys)
        return None  # the view process reads the keys

    def on_input(self) -> bool:
        return False

    def drained(self, drained: Drained) -> None:
        self._state = drained
        self.events.extend(drained.events)
        now = self.now()
        if drained.samples:
            self._sample = drained.samples[-1]
            if now - self._last_point_s >= 1.0 / SAMPLE_HZ:
                self._last_point_s = now
                self._points.append(trend_point(self._sample))
        self._maybe_send(now)

    def end(self) -> None:
        self.view.stop()  # waits for it to leave the alternate screen

    # --- snapshots -----------------------------------------------------------------------------

    def _maybe_send(self, now: float) -> None:
        if now - self._last_frame_s >= 1.0 / self.refresh_hz:
            self._last_frame_s = now
            self.send_once()

    def send_once(self) -> None:
        message = update_message(self.snapshot(), self._points)
        self._points = []
        self.view.send(message)
        self.frames += 1

    def snapshot(self) -> Snapshot:
        state, sample = self._state, self._sample
        law = str(sample[_LAW]) if sample is not None else ""
        return compose(
            self.static,
            self.trend,
            sample=sample,
            mode=str(sample[_MODE]) if sample is not None else "AUTO",
            controller=law,
            gains=self.gains,
            setpoint_pct=state.setpoint_pct if state is not None else math.nan,
            manual_u_v=state.manual_u_v if state is not None else 0.0,
            alarms=state.alarms if state is not None else (),
            recent_events=self.events,
            stats=state.stats if state is not None else None,
            misses=state.misses if state is not None else 0,
            dropped=state.dropped if state is not None else 0,
            log_bytes=state.log_bytes if state is not None else 0,
        )  # the view process puts its input line on it


class LoopSide:
    """What the console leaves in the loop's process: the keyboard's cbreak mode, set
    before the run and put back on every exit path (no thread), and the farewell."""

    def __init__(self, runtime: Any, keys: bool, stdin: Any = None) -> None:
        self.runtime = runtime
        self.reader = KeyReader(lambda key: None, stdin) if keys else None

    def start(self) -> None:
        if self.reader is not None:
            self.reader.enter()

    def stop(self) -> None:
        if self.reader is not None:
            self.reader.restore()

    def farewell(self, n: int = 6) -> str:
        """The last events, printed under the summary: the alternate screen is gone."""
        events = list(self.runtime.publisher.recent_events)[-n:]
        lines = ["last events:"] + [f"  {e.t_s:9.1f} s  {e.kind:<10} {e.message}" for e in events]
        lines.append(
            "console: snapshots from the log writer process, keys in the view process "
            "(none in the loop's)"
        )
        return "\n".join(lines)
