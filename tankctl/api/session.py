"""An interactive rig session, TCLab-style, for teaching and notebooks::

    with tankctl.open_rig("sim", speed="max") as rig:
        for t in rig.clock(600):
            rig.set_output_v(2.0 + 0.1 * (40.0 - rig.level_pct()))

It is the runtime of ``tankctl run`` (``tankctl.runtime.loop``) with the user's code as
its law: the loop keeps the absolute deadlines, reads, runs every safety check,
clamps, writes and logs every sample to MCAP; once per cycle it hands the reading to
the ``for`` body and waits for its answer. Leaving the ``with`` block, by its end, a
``break`` or any exception, stops the loop: 0 V and the log finished.

In real time the answer is due within one period: a body that takes longer trips the
loop (0 V) as a failing law does. Lock-step (``speed="max"``) waits for it.

A session is used from the thread that opened it (another thread is refused: two
threads would split the cycles between them). Every way a script can end stops the
loop at 0 V with the log finished: SIGTERM and SIGHUP (handlers installed while the
session is open, from the main thread, as ``tankctl run`` does), Ctrl-C, an
exception, and a session never closed (a finalizer, at garbage collection or at
interpreter exit). After ``close()`` every command raises ``SessionClosedError``.
"""

from __future__ import annotations

import math
import threading
import weakref
from collections.abc import Iterator, Sequence
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

from tankctl.api.lifetime import (
    SessionClosedError,
    SessionLifetime,
    SessionThreadError,
    finalize_session,
    real_number,
)
from tankctl.api.result import Run, read_run
from tankctl.config import FaultSpec, OutputLimits
from tankctl.core.bounds import MAX_RUN_S
from tankctl.core.errors import TankctlError, UsageError
from tankctl.core.units import v_to_pct
from tankctl.laws.base import LawInput, LawOutput
from tankctl.runtime.assembly import build_runtime
from tankctl.runtime.clock import Clock
from tankctl.runtime.loop import Command, RunResult, Runtime
from tankctl.runtime.plan import plan_run

if TYPE_CHECKING:
    from tankctl.api.liveplot import LivePlot

__all__ = ["RigSession", "SessionClosedError", "SessionLaw", "SessionThreadError", "open_rig"]

SESSION_LAW = "tankctl.api.session:SessionLaw"
"""How the session's law is named in the log (a user law: tankctl.laws.user)."""


class _Handoff:
    """Cycle k's reading to the user's thread and its answer back; numbered so a late
    answer is never taken for the next cycle's."""

    def __init__(self, timeout_s: float | None):
        self.cond = threading.Condition()
        self.timeout_s = timeout_s
        self.posted = 0
        self.answered = 0
        self.x: LawInput | None = None
        self.u_v = 0.0
        self.stopping = False
        self.finished = False

    def post(self, x: LawInput | None) -> bool:
        """Loop thread: hand over this cycle; True once the user answered it in time."""
        with self.cond:
            if self.stopping:
                return False
            self.posted += 1
            self.x = x
            self.cond.notify_all()
            n = self.posted
            return (
                self.cond.wait_for(
                    lambda: self.answered >= n or self.stopping, timeout=self.timeout_s
                )
                and not self.stopping
            )

    def take(self) -> bool:
        """User thread: wait for the next cycle; False once the loop has ended."""
        with self.cond:
            self.cond.wait_for(lambda: self.posted > self.answered or self.finished)
            return self.posted > self.answered and not self.finished

    def answer(self) -> None:
        with self.cond:
            self.answered = self.posted
            self.cond.notify_all()

    def stop(self, finished: bool = False) -> None:
        with self.cond:
            self.stopping = True
            self.finished = self.finished or finished
            self.cond.notify_all()


class SessionLaw:
    """The user's code as the loop's law: the output is what the user set for this cycle."""

    name = SESSION_LAW

    def __init__(self, limits: OutputLimits):
        self.u_min_v = limits.u_min_v
        self.u_max_v = limits.u_max_v
        self.handoff: _Handoff | None = None
        self.handed = False

    def update(self, x: LawInput) -> LawOutput:
        assert self.handoff is not None
        self.handed = True
        if not self.handoff.post(x):
            if self.handoff.stopping:
                return LawOutput(0.0, 0.0, math.nan)  # leaving: the last write is 0 V too
            # Raised into the loop, which trips (0 V) as for any failing law.
            raise RuntimeError("the session's code did not answer within one period")
        u = self.handoff.u_v
        return LawOutput(u, u, math.nan)


class _SessionClock:
    """The run's clock, plus a hand-over at the end of a cycle the law did not run in
    (held reading, TRIPPED): the user's loop still sees every cycle."""

    def __init__(self, inner: Clock, law: SessionLaw, handoff: _Handoff):
        self.inner = inner
        self.law = law
        self.handoff = handoff
        self.realtime = inner.realtime
        self.now_ns = inner.now_ns
        self.spend = inner.spend
        self._cycles = 0

    def sleep_until(self, deadline_ns: int) -> None:
        if self._cycles and not self.law.handed:
            self.handoff.post(None)
        self.law.handed = False
        self._cycles += 1
        self.inner.sleep_until(deadline_ns)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


class RigSession:
    """An open rig. ``clock(duration_s)`` yields t each cycle; in the body read the
    level and set the output. Use it as a context manager (``open_rig``); from the
    thread that opened it."""

    def __init__(
        self,
        rig: str = "sim",
        *,
        period_s: float | None = None,
        speed: str | float = "1",
        setpoint_pct: float = 0.0,
        log: str | Path | None = None,
        log_dir: str | Path | None = None,
        seed: int | None = None,
        faults: Sequence[FaultSpec | str] = (),
        config: str | None = None,
        sim_ao: str | Path | None = None,
    ):
        from tankctl.hal.sim.faults import parse_fault

        lockstep = str(speed) == "max"
        self.plan = plan_run(
            config=config,
            controller=SESSION_LAW,
            setpoint_pct=setpoint_pct,
            rig=rig,
            period_s=period_s,
            speed=str(speed),
            # The user's clock() decides the end; the loop runs until the block is left.
            duration_s=MAX_RUN_S if lockstep else None,
            log=None if log is None else str(log),
            log_dir=None if log_dir is None else str(log_dir),
            seed=seed,
            faults=[parse_fault(f) if isinstance(f, str) else f for f in faults],
            sim_ao=None if sim_ao is None else str(sim_ao),
        )
        self._lifetime: SessionLifetime | None = None
        self._owner: int | None = None
        self._handoff = _Handoff(None if lockstep else self.plan.run.period_s)

    # --- the with block ---------------------------------------------------------------------

    def __enter__(self) -> RigSession:
        from tankctl.laws.user import UserLaw
        from tankctl.runtime.clock import make_clock

        if self._lifetime is not None:
            raise SessionClosedError("a session is opened once: open a new one")
        clock = make_clock(self.plan.speed)
        runtime, _ = build_runtime(self.plan, clock=clock)
        law = runtime.controller.law
        assert isinstance(law, UserLaw) and isinstance(law.inner, SessionLaw)
        law.inner.handoff = self._handoff
        runtime.clock = _SessionClock(clock, law.inner, self._handoff)
        lifetime = self._lifetime = SessionLifetime(runtime, self._handoff)
        self._owner = threading.get_ident()
        lifetime.install_signals()
        # At garbage collection, or at interpreter exit with the session still open (a
        # script that never called close()): 0 V and the log finished.
        weakref.finalize(self, finalize_session, lifetime)
        lifetime.thread.start()
        return self

    @property
    def result(self) -> RunResult | None:
        """How the run ended (after ``close()``), or None."""
        return self._lifetime.result if self._lifetime is not None else None

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close(f"session left on {exc_type.__name__}" if exc_type else "session closed")

    def close(self, why: str = "session closed") -> RunResult | None:
        """Stop the loop (0 V, log finished) and wait for it; idempotent, from any thread.
        Every command after it raises ``SessionClosedError``."""
        if self._lifetime is None:
            return None
        return self._lifetime.close(why)

    # --- the user's side -----------------------------------------------------------------------

    def clock(self, duration_s: float) -> Iterator[float]:
        """Yield t (s since the start, on the loop's absolute deadlines) once per cycle up
        to ``duration_s``; the body's output applies to that cycle."""
        if not math.isfinite(duration_s) or duration_s < 0:
            raise UsageError(f"clock: duration must be a finite number >= 0, got {duration_s}")
        runtime = self._live()
        return self._cycles(runtime, duration_s)

    def _cycles(self, runtime: Runtime, duration_s: float) -> Iterator[float]:
        while self._handoff.take():
            t = runtime.t_s
            if t > duration_s + 1e-9:
                return
            yield t
            self._handoff.answer()
            if self._live_plot is not None:  # between cycles: the answer is in
                self._live_plot.draw_pending(background=self._handoff.timeout_s is not None)
        if self.result is not None and self.result.exit_code != 0:
            raise TankctlError(f"the run ended: {self.result.reason}")

    def level_pct(self) -> float:
        """This cycle's measured level (%); NaN while the reading is invalid."""
        runtime = self._live()
        x = self._handoff.x
        return v_to_pct(x.theta_v) if x is not None else runtime.level_pct

    def level_v(self) -> float:
        self._live()
        x = self._handoff.x
        return x.theta_v if x is not None else math.nan

    def level_rate_v_per_s(self) -> float:
        """The filtered derivative of the level the laws get (V/s)."""
        self._live()
        x = self._handoff.x
        return x.theta_dot if x is not None else math.nan

    def set_output_v(self, u_v: float) -> None:
        """The pump output for this cycle and after (clamped to the rig's limits by the
        loop; a non-finite value trips it, 0 V). Not a number (a str, None, a bool): a
        TypeError, and the output stays as it was."""
        value = real_number(u_v, "set_output_v")
        self._live()
        self._handoff.u_v = value

    def set_setpoint_pct(self, pct: float) -> None:
        """Log a setpoint (checked against the alarms; shown in the log and analyze)."""
        value = real_number(pct, "set_setpoint_pct")
        self._live().commands.put(Command("setpoint", value, source="session"))

    @property
    def mode(self) -> str:
        """AUTO, TRIPPED, ...; STOPPED after the end (a status: readable from any thread,
        and after ``close()``)."""
        return str(self._opened().mode)

    @property
    def t_s(self) -> float:
        """The run time of the current cycle (s); the last one after the end (a status)."""
        return self._opened().t_s

    @property
    def log_path(self) -> Path | None:
        return self.plan.log_path

    def read(self) -> Run:
        """The run's log, read back (after the block)."""
        lifetime = self._lifetime
        if self.plan.log_path is None or lifetime is None or lifetime.thread.is_alive():
            raise TankctlError("read() after the with block: the log is finished then")
        out = read_run(self.plan.log_path)
        if self.result is not None:
            out.exit_code, out.reason = self.result.exit_code, self.result.reason
        return out

    _live_plot: LivePlot | None = None

    def plot(self, every: int = 10, **options: Any) -> LivePlot:
        """TCLab-style live plot, called in the ``clock`` loop: every ``every``-th call
        updates it (at most twice a second), after the cycle's output is handed over (in
        real time from a thread, so a slow redraw never holds up the next cycle);
        outside the loop, at once. ``options`` (first call): see ``tankctl.live_plot``."""
        from tankctl.api.liveplot import session_plot

        if self._live_plot is None:
            self._live_plot = session_plot(self, **options)
        if self._lifetime is None or not self._lifetime.thread.is_alive():
            self._live_plot.wait()
            self._live_plot.update(force=True)  # outside the loop: now, to the end
        else:
            self._live_plot.request(every)
        return self._live_plot

    def _opened(self) -> Runtime:
        if self._lifetime is None:
            raise TankctlError("the rig is not open: use 'with tankctl.open_rig(...) as rig:'")
        return self._lifetime.runtime

    def _live(self) -> Runtime:
        """The running loop, for a command from the session's own thread."""
        lifetime = self._lifetime
        if lifetime is None:
            raise TankctlError("the rig is not open: use 'with tankctl.open_rig(...) as rig:'")
        if lifetime.closed or not lifetime.thread.is_alive():
            why = lifetime.result.reason if lifetime.result is not None else "closed"
            raise SessionClosedError(f"the session is closed ({why}): open a new one")
        if threading.get_ident() != self._owner:
            raise SessionThreadError(
                f"this session belongs to the thread that opened it "
                f"({self._owner}); use it from that thread only"
            )
        return lifetime.runtime


def open_rig(rig: str = "sim", **options: Any) -> RigSession:
    """Open ``rig`` (a name or path, as ``--rig``) for an interactive session; options:
    period_s, speed ("1" real time, "max" lock-step on the sim), setpoint_pct, log,
    log_dir, seed, faults (sim: "KIND@T[:D][=V]" as --fault), config, sim_ao (the virtual
    tank's output register file, as --sim-ao).
    Use as ``with tankctl.open_rig("sim") as rig: ...``."""
    return RigSession(rig, **options)
