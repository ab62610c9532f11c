"""``tankctl.live_plot``: a run plotting itself while it runs, as TCLab's Plotter does.

Built on ``tankctl.follow``: the plot reads the run's log and nothing else, so it costs
the loop nothing — it runs in another process than ``tankctl run``'s loop, and for an
``open_rig`` session it draws between the session's cycles (``rig.plot()``, after the
cycle's output was handed to the loop). Level and setpoint on top, pump output below,
the run's events (mode, setpoint, controller, alarms, faults, operator) as vertical
marks; redrawn at most every ``every_s`` (default 1 s, at least 0.5 s: ≤ 2 Hz).
A real-time session hands the redraw to a thread of its own and goes on at once: the
session's code must answer each cycle within one period, and a figure can take longer
than that to draw (a redraw still pending when the next is asked for is skipped).

In a Jupyter kernel the figure is a PNG in one display that is updated in place
(``IPython.display`` with a display id: works with any matplotlib backend); elsewhere
(a terminal, a script, a kernel-less ``python``) it prints one status line per update
and one per event, and needs no matplotlib. ``figure()`` draws the figure on demand.
"""

from __future__ import annotations

import io
import math
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np

from tankctl.api.follow import Follow, FollowEnd, LogBatch, follow
from tankctl.core.errors import UsageError

if TYPE_CHECKING:
    from tankctl.api.session import RigSession

__all__ = ["PLOT_FIELDS", "LivePlot", "live_plot"]

PLOT_FIELDS = ("t_s", "level_pct", "setpoint_pct", "u_v", "mode")
"""The sample columns a live plot keeps (the rest of each batch is not held)."""
MARKED = ("mode", "setpoint", "controller", "alarm", "fault", "operator")
"""Event kinds drawn as marks (``run``, ``overrun``, ``dropped`` are left to the log)."""
MIN_EVERY_S = 0.5
EVERY_S = 1.0
NOTEBOOK_EXTRA = "live_plot's figure needs matplotlib and IPython: pip install 'tankctl[notebook]'"


def in_notebook() -> bool:
    """A Jupyter kernel is running this code (its display can show and update images)."""
    ipython = sys.modules.get("IPython")
    if ipython is None:
        return False
    shell = ipython.get_ipython()
    return shell is not None and hasattr(shell, "kernel")


class LivePlot:
    """A figure (or status lines) kept up to date from a ``Follow``."""

    def __init__(
        self,
        source: Follow,
        *,
        every_s: float = EVERY_S,
        window_s: float | None = None,
        display: str = "auto",
        out: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ):
        if not (math.isfinite(every_s) and every_s >= MIN_EVERY_S):
            raise UsageError(f"live_plot: every_s must be >= {MIN_EVERY_S} s, got {every_s}")
        if window_s is not None and not (math.isfinite(window_s) and window_s > 0):
            raise UsageError(f"live_plot: window_s must be a number > 0, got {window_s}")
        if display not in ("auto", "notebook", "text"):
            raise UsageError(f"live_plot: display must be auto, notebook or text, not {display!r}")
        self.follow = source
        self.every_s, self.window_s = every_s, window_s
        self.mode = ("notebook" if in_notebook() else "text") if display == "auto" else display
        if self.mode == "notebook":
            _need_notebook()
        self._out = out
        self._clock = clock
        self._columns: dict[str, list[np.ndarray]] = {name: [] for name in PLOT_FIELDS}
        self._last_draw: float | None = None
        self._events_shown = 0
        self._fresh = False
        self._fig: Any = None
        self._handle: Any = None
        self._calls = 0
        self._pending = False
        self._worker: threading.Thread | None = None
        self.draws = 0
        """Updates made (figures shown or status lines printed)."""

    # --- data --------------------------------------------------------------------------------

    @property
    def end(self) -> FollowEnd | None:
        return self.follow.end

    @property
    def samples(self) -> dict[str, np.ndarray]:
        """Every sample so far, the plotted columns only."""
        out = {}
        for name, parts in self._columns.items():
            if len(parts) > 1:
                parts[:] = [np.concatenate(parts)]
            out[name] = parts[0] if parts else np.zeros(0)
        return out

    def _add(self, batch: LogBatch) -> None:
        if len(batch):
            for name in PLOT_FIELDS:
                self._columns[name].append(batch.samples[name])
        self._fresh = self._fresh or bool(batch)

    # --- updating ----------------------------------------------------------------------------

    def update(self, force: bool = False) -> bool:
        """Read what is new; redraw if ``every_s`` passed (or ``force``, or the run just
        ended). Never waits. True if it drew."""
        was_open = self.end is None
        self._add(self.follow.poll())
        ended = was_open and self.end is not None
        now = self._clock()
        due = self._last_draw is None or now - self._last_draw >= self.every_s
        if not (force or ended or (due and self._fresh)):
            return False
        self._last_draw = now
        self._fresh = False
        self.draws += 1
        if self.mode == "notebook":
            self._show()
        else:
            self._status(ended)
        return True

    def run(self) -> FollowEnd:
        """Update until the run ends (or the follow's timeout); returns why it ended."""
        while self.end is None:
            self.update()
            if self.end is None:
                self.follow._sleep(self.follow.poll_s)
        return self.end

    def request(self, every: int) -> None:
        """A session's cycle: every ``every``-th call asks for an update (``draw_pending``)."""
        if not (isinstance(every, int) and every >= 1):
            raise UsageError(f"plot: every must be a whole number of cycles >= 1, got {every!r}")
        self._calls += 1
        if self._calls % every == 0:
            self._pending = True

    def draw_pending(self, background: bool = False) -> None:
        """The asked-for update, if any: the session calls it between its cycles;
        ``background``: in a thread, skipped while the previous one still draws."""
        if not self._pending:
            return
        self._pending = False
        if not background:
            self.wait()
            self.update()
        elif self._worker is None or not self._worker.is_alive():
            self._worker = threading.Thread(target=self.update, name="tankctl-plot", daemon=True)
            self._worker.start()

    def wait(self) -> None:
        """Until a background redraw is done (before this thread touches the plot)."""
        if self._worker is not None:
            self._worker.join()
            self._worker = None

    # --- output ------------------------------------------------------------------------------

    def _status(self, ended: bool) -> None:
        out = self._out or sys.stdout
        events = self.follow.events
        for ev in events[self._events_shown :]:
            t_s = ev.get("t_s", math.nan)
            print(f"  {t_s:8.1f} s  {ev.get('kind')}: {ev.get('message')}", file=out)
        self._events_shown = len(events)
        cols = self.samples
        if len(cols["t_s"]):
            print(
                f"t {cols['t_s'][-1]:8.1f} s  level {cols['level_pct'][-1]:5.1f} %  "
                f"setpoint {cols['setpoint_pct'][-1]:5.1f} %  u {cols['u_v'][-1]:4.2f} V  "
                f"{cols['mode'][-1]}",
                file=out,
            )
        if ended and self.end is not None:
            print(f"ended: {self.end}", file=out)
        out.flush()

    def _show(self) -> None:
        from importlib import import_module

        ipd: Any = import_module("IPython.display")  # untyped: its calls are Any here
        image = ipd.Image(data=self.png(), format="png")
        if self._handle is None:
            self._handle = ipd.display(image, display_id=True)
        else:
            self._handle.update(image)

    def png(self, dpi: int = 80) -> bytes:
        buf = io.BytesIO()
        self.figure().savefig(buf, format="png", dpi=dpi)
        return buf.getvalue()

    def figure(self) -> Any:
        """The matplotlib figure with everything so far (drawn now)."""
        _need_notebook(ipython=False)
        from matplotlib.figure import Figure

        if self._fig is None:
            self._fig = Figure(figsize=(8, 4.5), layout="constrained")
            top, bottom = self._fig.subplots(2, 1, sharex=True)
            top.set_ylabel("level (%)")
            bottom.set_ylabel("pump (V)")
            bottom.set_xlabel("t (s)")
            self._lines = (
                top.plot([], [], label="level")[0],
                top.plot([], [], "k--", linewidth=0.8, label="setpoint")[0],
                bottom.plot([], [], linewidth=0.8, label="u")[0],
            )
            top.legend(loc="lower right")
            self._axes = (top, bottom)
            self._marked = 0
        cols = self.samples
        t = cols["t_s"]
        for line, name in zip(self._lines, ("level_pct", "setpoint_pct", "u_v"), strict=True):
            line.set_data(t, cols[name])
        self._mark_events()
        top, bottom = self._axes
        if len(t):
            t0 = t[0] if self.window_s is None else max(t[0], t[-1] - self.window_s)
            bottom.set_xlim(t0, max(t[-1], t0 + 1.0))
            for ax in self._axes:
                ax.relim()
                ax.autoscale_view(scalex=False)
        name = self.follow.path.name
        top.set_title((name if self.end is None else f"{name}: {self.end}")[:100], fontsize=9)
        return self._fig

    def _mark_events(self) -> None:
        top, bottom = self._axes
        events = self.follow.events
        for ev in events[self._marked :]:
            kind = ev.get("kind")
            if kind not in MARKED or not isinstance(ev.get("t_s"), int | float):
                continue
            color = "tab:red" if kind in ("alarm", "fault") else "0.6"
            for ax in (top, bottom):
                ax.axvline(ev["t_s"], color=color, linewidth=0.6, linestyle=":")
            top.annotate(
                str(kind), (ev["t_s"], 1.0), xycoords=("data", "axes fraction"),
                fontsize=7, color=color, rotation=90, va="top", ha="right",
            )  # fmt: skip
        self._marked = len(events)


def _need_notebook(ipython: bool = True) -> None:
    try:
        import matplotlib  # noqa: F401

        if ipython:
            import IPython  # noqa: F401
    except ImportError:
        raise UsageError(NOTEBOOK_EXTRA) from None


def session_plot(session: RigSession, **options: Any) -> LivePlot:
    """The live plot of an ``open_rig`` session's log."""
    if session.log_path is None:
        raise UsageError("plot: this session writes no log (the plot follows the log)")
    return LivePlot(Follow(session.log_path), **options)


def live_plot(
    path_or_session: str | Path | RigSession,
    *,
    timeout_s: float | None = None,
    stall_s: float = 10.0,
    block: bool = True,
    **options: Any,
) -> LivePlot:
    """Plot a run while it runs. With a log path: follow it and keep the plot updated
    until the run ends (``block=False``: return at once, then call ``update()``); with
    an ``open_rig`` session: its plot, which ``rig.plot(every=N)`` updates from the
    session's loop. Options: ``every_s`` (≥ 0.5), ``window_s`` (the last N s only),
    ``display`` ("auto", "notebook", "text"), ``out`` (text: where status lines go)."""
    from tankctl.api.session import RigSession

    if isinstance(path_or_session, RigSession):
        return path_or_session.plot(every=1, **options)
    plot = LivePlot(follow(path_or_session, timeout_s=timeout_s, stall_s=stall_s), **options)
    if block:
        plot.run()
    return plot
