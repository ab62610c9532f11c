"""The console driver: a key thread and a render (or feeder) thread. The loop
thread never calls into any of it.

With a ``ViewProcess`` (what ``tankctl run`` uses) the frames are drawn by a
separate process (``tankctl.console.view``) and the thread here only copies a
snapshot and sends it; without one (tests, embedding) the thread draws with
rich ``Live`` on the alternate screen itself.

The render thread wakes 20 times a second of wall time to add the newest
sample to the trend (a few µs), and renders at ``refresh_hz`` (≤ 10 Hz; sooner
after a key, but never more than 10 frames a second). Each frame's CPU time is
measured and shown, so its effect on the loop can be judged on the screen.

A frame is a few ms of CPU. On Linux the render thread alone runs at nice 10,
so when the loop thread wakes while a frame is being drawn the scheduler gives
the CPU to the loop (at nice 0 a 3 ms burst could hold a CPU the loop needs on a
busy 2-core machine). Rendering also holds the GIL: with Python's default 5 ms
switch interval a frame could make the loop wait that long for it after its
wake-up; the runtime lowers the interval to 0.1 ms for every real-time run
(docs/performance.md), which bounds that wait.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import threading
import time
import traceback
from typing import TYPE_CHECKING, Any

from rich.console import Console
from rich.live import Live
from rich.text import Text

from tankctl.console import layout
from tankctl.console.keys import Current, KeyHandler, Limits
from tankctl.console.snapshot import Snapshot, Static, observe, take, trend_point
from tankctl.console.terminal import KeyReader
from tankctl.console.trend import TrendBuffer
from tankctl.console.view import RENDER_NICE, Point, ViewProcess, update_message
from tankctl.core.errors import EXIT_INTERRUPTED

if TYPE_CHECKING:
    from tankctl.runtime.loop import Runtime

MAX_HZ = 10.0
SAMPLE_HZ = 20.0


class ConsoleDriver:
    def __init__(
        self,
        runtime: Runtime,
        static: Static,
        *,
        console: Console | None = None,
        keys: bool = True,
        stdin: Any = None,
        refresh_hz: float = 4.0,
        screen: bool = True,
        view: ViewProcess | None = None,
    ):
        self.runtime = runtime
        self.static = static
        self.console = console or Console()
        self.refresh_hz = min(refresh_hz, MAX_HZ)
        self.trend = TrendBuffer()
        self.handler = KeyHandler(Limits.of(static))
        self.reader = KeyReader(self.on_key, stdin) if keys else None
        self.view = view
        self._points: list[Point] = []
        self._last_t = math.nan
        self.live = Live(
            console=self.console,
            screen=screen,
            auto_refresh=False,
            redirect_stdout=False,
            redirect_stderr=False,
        )
        self.frames = 0
        self.render_cpu_s = 0.0
        self.error: str | None = None
        self.render_tid: int | None = None
        self._last_ms = float("nan")
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="tankctl-console", daemon=True)

    # --- lifecycle (main thread) ------------------------------------------------------------

    def start(self) -> None:
        try:
            if self.view is not None:
                self.view.start(self.static)
            else:
                self.live.start()
            if self.reader is not None:
                self.reader.start()
            self._thread.start()
        except BaseException:
            self.stop()
            raise

    def stop(self) -> None:
        """Stop rendering and reading keys; the terminal as it was."""
        self._stop.set()
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2)
        try:
            if self.reader is not None:
                self.reader.stop()
        finally:
            if self.view is not None:
                self.view.stop()  # waits for it to leave the alternate screen
            else:
                self.live.stop()

    # --- keys (key thread) --------------------------------------------------------------------

    def on_key(self, key: str) -> None:
        if key == "ctrl-c":  # only seen where the terminal does not turn it into SIGINT
            self.runtime.request_stop("interrupted (Ctrl-C)", EXIT_INTERRUPTED)
            return
        rt = self.runtime
        cur = Current(setpoint_pct=rt.setpoint_pct, manual_u_v=rt.manual_u_v, mode=str(rt.mode))
        for cmd in self.handler.feed(key, cur):
            rt.commands.put(cmd)
        self._wake.set()

    # --- rendering (render thread) ------------------------------------------------------------

    def _run(self) -> None:
        self.render_tid = threading.get_native_id()
        lower_thread_priority(RENDER_NICE)
        period = 1.0 / self.refresh_hz
        min_gap = 1.0 / MAX_HZ
        last = -1.0
        while not self._stop.is_set():
            try:
                if self.view is not None:
                    self._collect_point()
                else:
                    observe(self.trend, self.runtime)
            except Exception as exc:  # keep drawing without the trend rather than stop
                self.error = self.error or f"trend: {type(exc).__name__}: {exc}"
            now = time.monotonic()
            keyed = self._wake.is_set()
            if now - last >= period or (keyed and now - last >= min_gap):
                self._wake.clear()
                last = now
                if self.view is not None:
                    self.send_once()
                else:
                    self.render_once()
            self._wake.wait(1.0 / SAMPLE_HZ)

    def snapshot(self) -> Snapshot:
        return take(self.runtime, self.static, self.trend).with_view(
            prompt=self.handler.prompt_line(),
            notice=self.handler.notice,
            details=self.handler.details,
            render_ms=self._last_ms,
            keys=self.reader is not None,
        )

    def _collect_point(self) -> None:
        sample = self.runtime.publisher.latest
        if sample is not None and sample[0] != self._last_t:
            self._last_t = sample[0]
            self._points.append(trend_point(sample))

    def send_once(self) -> None:
        """One update to the view process: the snapshot and the trend points since the last."""
        assert self.view is not None
        t0 = time.thread_time()
        try:
            message = update_message(self.snapshot(), self._points)
        except Exception as exc:  # never take the run down
            self.error = self.error or f"snapshot: {type(exc).__name__}: {exc}"
            return
        self._points = []
        if not self.view.send(message) and self.view.error:
            self.error = self.error or self.view.error
        cpu = time.thread_time() - t0
        self.frames += 1
        self.render_cpu_s += cpu

    def frame(self) -> layout.Frame:
        """The renderable for the current state (also used by tests)."""
        size = self.console.size
        snap = self.snapshot()
        return layout.render(
            snap, size.width, size.height, ascii_only=self.console.options.ascii_only
        )

    def render_once(self) -> None:
        t0 = time.thread_time()
        try:
            self.live.update(self.frame(), refresh=True)
        except Exception as exc:  # a render bug must never take the run down
            if self.error is None:
                self.error = "".join(traceback.format_exception_only(exc)).strip()
            with contextlib.suppress(Exception):
                self.live.update(
                    Text(
                        f"console render failed: {self.error}\n"
                        "the loop keeps running; q then y, or Ctrl-C, stops it"
                    ),
                    refresh=True,
                )
        cpu = time.thread_time() - t0
        self.frames += 1
        self.render_cpu_s += cpu
        self._last_ms = cpu * 1e3

    def farewell(self, n: int = 6) -> str:
        """The last events, printed under the summary: the alternate screen is gone."""
        events = list(self.runtime.publisher.recent_events)[-n:]
        lines = ["last events:"] + [f"  {e.t_s:9.1f} s  {e.kind:<10} {e.message}" for e in events]
        if self.frames:
            what = "snapshot sent" if self.view is not None else "frame drawn"
            lines.append(
                f"console, loop process: {self.frames} × {what}, "
                f"{self.render_cpu_s / self.frames * 1e3:.2f} ms CPU each"
            )
        if self.error:
            lines.append(f"console error: {self.error}")
        return "\n".join(lines)


def lower_thread_priority(nice: int) -> bool:
    """Linux: set the calling thread's nice value (threads have their own there; raising
    it needs no privilege). Elsewhere setpriority acts on the whole process: left alone."""
    lowered = False
    if sys.platform == "linux":
        tid = threading.get_native_id()
        try:
            if os.getpriority(os.PRIO_PROCESS, tid) < nice:  # only ever lower the priority
                os.setpriority(os.PRIO_PROCESS, tid, nice)
            lowered = True
        except OSError:
            lowered = False
    return lowered
