"""How an API session ends, whatever the script does (docs/api.md): the loop thread,
SIGTERM/SIGHUP handlers, the finalizer of a session never closed, and the errors a
command gets after the end or from another thread.

``SessionLifetime`` holds what stops a session's loop apart from the session object
itself: the finalizer and the signal handlers keep this, not the session, so a session
nobody refers to can be collected (and its finalizer then stops the loop)."""

from __future__ import annotations

import numbers
import signal
import threading
from collections.abc import Callable
from types import FrameType
from typing import TYPE_CHECKING, Any

from tankctl.core.errors import EXIT_INTERRUPTED, TankctlError
from tankctl.runtime.loop import RunResult, Runtime

if TYPE_CHECKING:
    from tankctl.api.session import _Handoff

__all__ = [
    "SessionClosedError",
    "SessionLifetime",
    "SessionThreadError",
    "finalize_session",
    "real_number",
]


class SessionClosedError(TankctlError):
    """A command to a session after ``close()`` (or after its loop ended)."""


class SessionThreadError(TankctlError):
    """A command from a thread other than the one that opened the session."""


def real_number(value: object, what: str) -> float:
    """A number for a command, as a float: a str, None or a bool is a TypeError (it would
    otherwise pass as a number: float("3.0"), True as 1 V)."""
    if type(value) is float:
        return value
    if isinstance(value, bool):
        pass
    elif isinstance(value, numbers.Real):
        return float(value)
    raise TypeError(f"{what}: expected a number, got {value!r} ({type(value).__name__})")


class SessionLifetime:
    """The loop thread of one session and everything that stops it."""

    def __init__(self, runtime: Runtime, handoff: _Handoff) -> None:
        self.runtime = runtime
        self.handoff = handoff
        self.result: RunResult | None = None
        self.thread = threading.Thread(target=self._run, name="tankctl-session", daemon=True)
        self.closed = False
        self._signals: list[tuple[int, Any]] = []
        self._on_signal: Callable[[int, FrameType | None], None] | None = None

    def _run(self) -> None:
        try:
            self.result = self.runtime.run()  # every exit path: 0 V, log finished
        finally:
            self.handoff.stop(finished=True)

    def stop(self, why: str, exit_code: int = 0) -> None:
        """Ask the loop to stop (0 V, log finished); never waits."""
        self.closed = True
        self.runtime.request_stop(why, exit_code)
        self.handoff.stop()

    def close(self, why: str) -> RunResult | None:
        """Stop the loop and wait for it; idempotent, from any thread."""
        self.stop(why)
        if self.thread.ident is not None and self.thread is not threading.current_thread():
            self.thread.join()
        self.restore_signals()
        return self.result

    def install_signals(self) -> None:
        """SIGTERM and SIGHUP stop the loop at 0 V, then do what they did before (the
        default: end the script, exit 130, its ``with`` blocks unwound). Only from the main
        thread (Python's rule for handlers)."""
        if threading.current_thread() is not threading.main_thread():
            return

        def on_signal(signum: int, frame: FrameType | None) -> None:
            name = "hang-up (SIGHUP)" if signum == getattr(signal, "SIGHUP", None) else "SIGTERM"
            self.stop(f"terminated ({name})", EXIT_INTERRUPTED)
            previous = dict(self._signals).get(signum, signal.SIG_DFL)
            self.restore_signals()
            if callable(previous):
                previous(signum, frame)
            elif previous != signal.SIG_IGN:
                # The default would end the process at once, the loop thread with it: end
                # the script instead, so ``with`` and the finalizer wait for 0 V.
                raise SystemExit(EXIT_INTERRUPTED)

        self._on_signal = on_signal
        for name in ("SIGTERM", "SIGHUP"):
            signum = getattr(signal, name, None)
            if signum is not None:
                self._signals.append((signum, signal.signal(signum, on_signal)))

    def restore_signals(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return  # a finalizer run by another thread: leave the handlers to exit
        signals, self._signals = self._signals, []
        for signum, previous in signals:
            if signal.getsignal(signum) is self._on_signal:  # not replaced since
                signal.signal(signum, previous)


def finalize_session(lifetime: SessionLifetime) -> None:
    """A session never closed: collected, or the interpreter exits with it open."""
    if not lifetime.closed or lifetime.thread.is_alive():
        lifetime.close("session never closed: stopped by its finalizer")
