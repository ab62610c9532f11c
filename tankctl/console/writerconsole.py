"""The operator console fed from the log writer process (docs/performance-process-model.md).

When the log has its own process (a real-time ``tankctl run`` on POSIX), the
console's two jobs that used to be threads in the loop's process run there
instead, between drains: reading keys, and sending snapshots to the view process
(``console.view``, which draws them). The loop's process keeps no console thread:
it only puts the keyboard in cbreak mode and back (``LoopSide``), one system
call each.

What a snapshot shows comes from what the writer drained: the newest sample,
the events, the stats it computed, the file's size; the operator's target, the
manual output and the active alarms from the header (the loop's ``share``, on
every change). Keys become commands in the command ring (32 slots), which the
loop polls every cycle and takes at most ``COMMANDS_PER_CYCLE`` of; what the ring
refuses waits here, in order, up to ``COMMANDS_PENDING`` (then keys are refused
with a notice): the same bounds as the loop's own inbox, without ever blocking
the writer.
"""

from __future__ import annotations

import math
import os
import signal
import sys
import time
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from tankctl.console.keys import Current, KeyHandler, Limits
from tankctl.console.snapshot import Snapshot, Static, compose, trend_point
from tankctl.console.terminal import KeyReader, decode, windows_keys
from tankctl.console.trend import TrendBuffer
from tankctl.console.view import Point, ViewProcess, update_message
from tankctl.log.schema import SAMPLE_INDEX, Event
from tankctl.log.writerprocess import CommandSink, Drained
from tankctl.runtime.loop import COMMANDS_PENDING, Command

if TYPE_CHECKING:
    from tankctl.config import GainSet

MAX_HZ = 10.0
"""Frames a second at most (sooner after a key, never more often than this)."""
SAMPLE_HZ = 20.0
"""Trend points a second of wall time (the newest sample of a drain, at most this often)."""
_MODE = SAMPLE_INDEX["mode"]
_LAW = SAMPLE_INDEX["controller"]


class WriterConsole:
    """A ``log.writerprocess.WriterView``: keys and snapshots in the writer process."""

    def __init__(
        self,
        static: Static,
        gains: GainSet,
        *,
        keys_fd: int | None,
        refresh_hz: float = 4.0,
        view: ViewProcess | None = None,
        now: Callable[[], float] = time.monotonic,
    ) -> None:
        self.static = static
        self.gains = gains
        self.keys_fd = keys_fd
        self.refresh_hz = min(refresh_hz, MAX_HZ)
        self.view = view or ViewProcess()
        self.now = now
        self.handler = KeyHandler(
            Limits(
                setpoint_min_pct=0.0,
                setpoint_max_pct=static.setpoint_max_pct,
                u_min_v=static.u_min_v,
                u_max_v=static.u_max_v,
                laws=static.laws,
            ),
            now=now,
        )
        self.trend = TrendBuffer()
        """Kept empty here: the view process has the trend (it gets the points)."""
        self.events: deque[Event] = deque(maxlen=200)
        self.frames = 0
        self.refused = 0
        """Commands refused because COMMANDS_PENDING were already waiting."""
        self._sink: CommandSink | None = None
        self._state: Drained | None = None
        self._sample: tuple[Any, ...] | None = None
        self._points: list[Point] = []
        self._backlog: deque[Command] = deque()
        self._last_frame_s = -math.inf
        self._last_point_s = -math.inf
        self._keyed = False

    # --- WriterView --------------------------------------------------------------------------

    def begin(self, commands: CommandSink) -> int | None:
        self._sink = commands
        self.view.start(self.static)
        return self.keys_fd

    def on_input(self) -> bool:
        assert self.keys_fd is not None
        if sys.platform == "win32":  # the console's key events, not a byte stream
            import msvcrt

            getwch = getattr(msvcrt, "getwch")  # noqa: B009 - the stubs have it on win32 only
            kbhit = getattr(msvcrt, "kbhit")  # noqa: B009
            while kbhit():
                for key in windows_keys(getwch):
                    self.key(key)
            return True
        else:
            try:
                data = os.read(self.keys_fd, 256)
            except OSError:
                return False
            if not data:
                return False  # end of input: the terminal went away
            for key in decode(data.decode("utf-8", errors="replace")):
                self.key(key)
            return True

    def drained(self, drained: Drained) -> None:
        self._state = drained
        self.events.extend(drained.events)
        now = self.now()
        if drained.samples:
            self._sample = drained.samples[-1]
            if now - self._last_point_s >= 1.0 / SAMPLE_HZ:
                self._last_point_s = now
                self._points.append(trend_point(self._sample))
        self._hand_over()
        self._maybe_send(now)

    def end(self) -> None:
        self.view.stop()  # waits for it to leave the alternate screen

    # --- keys --------------------------------------------------------------------------------

    def key(self, key: str) -> None:
        """One key: its commands into the command ring, a frame soon after."""
        if key == "ctrl-c":  # only seen where the terminal does not turn it into SIGINT
            os.kill(os.getppid(), signal.SIGINT)  # the loop's own Ctrl-C path (exit 130)
            return
        for cmd in self.handler.feed(key, self.current()):
            if len(self._backlog) >= COMMANDS_PENDING:
                self.refused += 1
                self.handler.notice = "too many commands waiting: key ignored"
                continue
            self._backlog.append(cmd)
        self._hand_over()
        self._keyed = True
        self._maybe_send(self.now())

    def current(self) -> Current:
        state, sample = self._state, self._sample
        return Current(
            setpoint_pct=state.setpoint_pct if state is not None else math.nan,
            manual_u_v=state.manual_u_v if state is not None else 0.0,
            mode=str(sample[_MODE]) if sample is not None else "AUTO",
        )

    def _hand_over(self) -> None:
        """Oldest first, while the ring takes them (it refuses when 32 wait)."""
        backlog, sink = self._backlog, self._sink
        while backlog and sink is not None and sink.put(backlog[0]):
            backlog.popleft()

    # --- snapshots -----------------------------------------------------------------------------

    def _maybe_send(self, now: float) -> None:
        gap = now - self._last_frame_s
        if gap >= 1.0 / self.refresh_hz or (self._keyed and gap >= 1.0 / MAX_HZ):
            self._keyed = False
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
        ).with_view(
            prompt=self.handler.prompt_line(),
            notice=self.handler.notice,
            details=self.handler.details,
            keys=self.keys_fd is not None,
        )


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
        lines.append("console: keys and snapshots in the log writer process (none in the loop's)")
        return "\n".join(lines)
