"""The control loop: one fixed-order cycle per period, the same for every backend.

    wait for deadline k → read → safety checks → law → clamp → write → publish

Deadlines are ``start + k·period``. A cycle that wakes a full period late skips
to the newest deadline (no burst of catch-up cycles) and counts the missed ones;
``max_consecutive_misses`` in a row trip the pump. Every way out of ``run`` —
end of duration, stop command, signal, exception — drives the pump to 0 V, logs
why and finishes the log.
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from queue import Empty, SimpleQueue
from typing import Any

from tankctl.config import LAWS, GainSet, OutputLimits
from tankctl.core.errors import EXIT_FAULT, EXIT_INTERRUPTED, EXIT_OK, ConfigError, TankctlError
from tankctl.core.units import clamp, pct_to_v, s_to_ns, v_to_pct
from tankctl.hal import Rig
from tankctl.hal.relay import HeartbeatRelay, RelayState, dropped_at_s, relay_of
from tankctl.hal.sim.faults import FaultSet
from tankctl.laws.base import NO_TERMS, law_terms
from tankctl.log.schema import Stats
from tankctl.log.writer import LogSink
from tankctl.runtime import forkguard
from tankctl.runtime.clock import Clock, RealTimeClock
from tankctl.runtime.controller import Controller
from tankctl.runtime.heartbeat import LOOP_STARTED, OPENING, Heartbeat
from tankctl.runtime.parentwatch import ParentWatch
from tankctl.runtime.safety import SafetyMonitor, Verdict

_STATUS_NAMES = ("OK", "SENSOR_FAULT", "READ_ERROR")
_PCT_PER_V = v_to_pct(1.0)
_NAN = math.nan


class Mode(StrEnum):
    AUTO = "AUTO"
    MANUAL = "MANUAL"
    TRIPPED = "TRIPPED"
    STOPPED = "STOPPED"


class CommandKind(StrEnum):
    """The operator actions (a StrEnum: producers may pass the plain string)."""

    SETPOINT = "setpoint"
    AUTO = "auto"
    MANUAL = "manual"
    OUTPUT = "output"
    CONTROLLER = "controller"
    ACK = "ack"
    STOP = "stop"
    INVALID = "invalid"


_REFUSED_WHEN_TRIPPED = frozenset({CommandKind.AUTO, CommandKind.MANUAL, CommandKind.OUTPUT})


@dataclass(frozen=True)
class Command:
    """An operator action. kind: setpoint (pct), auto, manual (optional volts), output
    (volts, in MANUAL), controller (law name), ack, stop; ``invalid`` (value: why)
    records a refused console entry or command-file line."""

    kind: str
    value: float | str | None = None
    source: str = "operator"


COMMANDS_PER_CYCLE = 8
"""At most this many operator commands are applied in one cycle; the rest wait."""

COMMANDS_PENDING = 256
"""A source that has this many commands waiting is held (``put`` blocks): a flood
slows its writer down, never the loop."""


class Commands:
    """Thread-safe inbox from the console, a pipe or a test; the loop takes at most
    ``COMMANDS_PER_CYCLE`` a cycle (``drain``), never blocking; ``put`` blocks a source
    while ``capacity`` commands wait."""

    def __init__(self, capacity: int = COMMANDS_PENDING) -> None:
        self._q: SimpleQueue[Command] = SimpleQueue()
        self._room = threading.BoundedSemaphore(capacity)

    def put(self, command: Command, timeout: float | None = None) -> bool:
        """Queue ``command``; wait (the source's thread) while the inbox is full. False if
        ``timeout`` passed first (the command was not queued)."""
        if not self._room.acquire(timeout=timeout):
            return False
        self._q.put(command)
        return True

    def empty(self) -> bool:
        return self._q.empty()

    def drain(self, limit: int | None = None) -> list[Command]:
        out: list[Command] = []
        while limit is None or len(out) < limit:
            try:
                out.append(self._q.get_nowait())
            except Empty:
                break
            self._room.release()
        return out


@dataclass(frozen=True)
class RuntimeStatus:
    """What the runtime shows the operator at one instant (``Runtime.status()``)."""

    mode: str
    controller: str
    gains: GainSet
    setpoint_pct: float
    manual_u_v: float
    alarms: tuple[str, ...]
    """Names of the active level alarms (HH, H, L, LL)."""
    misses: int
    dropped: int
    sample: tuple[Any, ...] | None
    """The newest sample tuple (fields: ``log.schema.SAMPLE_INDEX``), None before the first."""
    stats: Stats | None
    backend: str
    description: str
    period_s: float
    setpoint_max_pct: float
    """The H alarm: setpoints above it are refused."""
    u_min_v: float
    u_max_v: float
    heartbeat_relay: str = RelayState.OFF
    """The heartbeat relay: off, held, toggling or dropped (``hal.relay.RelayState``)."""


@dataclass
class RunResult:
    exit_code: int
    reason: str
    samples: int
    misses: int
    """Deadlines the loop missed (it skipped those cycles)."""
    dropped: int
    """Samples refused by a full log queue."""
    final_level_pct: float
    final_mode: str
    trips: int
    lost: int = 0
    """Samples made that a dead log writer never wrote."""


_FLOOD_QUIET = frozenset({"operator", "setpoint", "controller"})
"""Event kinds a command flood's commands make; mode changes are always logged."""


class _LawFault(Exception):
    pass


class LawEndedError(TankctlError):
    """The control law raised SystemExit, GeneratorExit or another BaseException (not
    Ctrl-C): it tried to end the process. The loop ends at 0 V with this as the reason."""

    def __init__(self, law: str, exc: BaseException):
        what = type(exc).__name__ + (f"({exc})" if str(exc) else "")
        super().__init__(f"the control law {law} ended the process ({what})")


def _no_beat(k: int) -> None:
    pass


def _no_relay() -> bool:
    return True


def _number(value: object) -> float | None:
    """A command's value as a float; None for what is not a real number (a string, None,
    a bool: ``True`` is not 1 V)."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    return None


class Runtime:
    """The control loop: one fixed-order cycle per period on absolute deadlines
    (read → safety checks → law → clamp → write → publish), the same for every backend.

    Build one with ``tankctl.runtime.assembly.build_runtime(plan)``; ``run()`` runs it to the
    end and always leaves the pump at 0 V.

    :param rig: the tank (``tankctl.hal.Rig``).
    :param clock: real-time, scaled or virtual (lock-step) clock.
    :param controller: the law with its derivative filter and setpoint path.
    :param safety: NE43 validation, alarms and trips.
    :param publisher: where samples and events go (the log writer); never blocks the loop.
    :param limits: the output clamp.
    :param period_s: sample period.
    :param duration_s: run length, or None to run until stopped.
    :param setpoints: ``(t_s, pct)`` changes; the first is the initial setpoint.
    :param faults: faults injected into the virtual tank.
    :param commands: the operator inbox (console, command file, tests).
    :param max_consecutive_misses: that many missed deadlines in a row trip the loop.
    :param realtime: SCHED_FIFO, CPU pinning and gc off for the loop thread.
    :param heartbeat: beaten every cycle for the supervisor's hung-loop watchdog.
    """

    def __init__(
        self,
        *,
        rig: Rig,
        clock: Clock,
        controller: Controller,
        safety: SafetyMonitor,
        publisher: LogSink,
        limits: OutputLimits,
        period_s: float,
        duration_s: float | None,
        setpoints: Sequence[tuple[float, float]],
        faults: FaultSet | None = None,
        commands: Commands | None = None,
        max_consecutive_misses: int = 10,
        realtime: bool = False,
        heartbeat: Heartbeat | None = None,
        parent: ParentWatch | None = None,
    ):
        self.rig = rig
        self.clock = clock
        self.controller = controller
        self.safety = safety
        self.publisher = publisher
        self.limits = limits
        self.period_s = period_s
        self.period_ns = s_to_ns(period_s)
        self.end_k = None if duration_s is None else math.floor(duration_s / period_s + 1e-9)
        self.setpoints = sorted(setpoints)
        self.faults = faults or FaultSet()
        self.commands = commands or Commands()
        self.max_consecutive_misses = max_consecutive_misses
        self.realtime = realtime
        """--realtime: SCHED_FIFO, CPU pinning and gc off for the loop thread."""
        self.heartbeat = heartbeat
        """Beaten after every write; DONE once 0 V is written (the supervisor's watchdog)."""
        self.parent = parent
        """The supervisor, polled every few cycles: the loop stops at 0 V if it died."""
        self._flood: list[int] | None = None
        """During a command flood: [commands applied, events left out]."""
        self._quiet = False
        """Applying a flood's commands: their events are counted, not logged."""
        self.mode = Mode.AUTO
        self.u_v = 0.0
        self.manual_u_v = 0.0
        self.setpoint_pct = self.setpoints[0][1] if self.setpoints else 0.0
        self.controller.path.set_target(pct_to_v(self.setpoint_pct))
        self.samples = 0
        self.misses = 0
        self.trips = 0
        self.consecutive_misses = 0
        self.t_s = 0.0
        self.level_pct = _NAN
        self._next_setpoint = 0
        self._stop: tuple[str, int] | None = None
        self._pid = os.getpid()
        """The loop process: a forked copy (a law's fork) never runs the exit path."""
        self._fatal: str | None = None
        self.relay: HeartbeatRelay | None = None
        """The rig's heartbeat relay, known once it is open (``hal.relay``)."""
        self._relay_down = False

    # --- control from outside (signals, console) -------------------------------------------

    def status(self) -> RuntimeStatus:
        """A read-only snapshot for the console, status lines and summary (any thread)."""
        pub = self.publisher
        return RuntimeStatus(
            mode=str(self.mode),
            controller=self.controller.name,
            gains=self.controller.gains,
            setpoint_pct=self.setpoint_pct,
            manual_u_v=self.manual_u_v,
            alarms=tuple(self.safety.active_alarms()),
            misses=self.misses,
            dropped=pub.dropped,
            sample=pub.latest,
            stats=pub.latest_stats,
            backend=self.rig.backend,
            description=self.rig.description,
            period_s=self.period_s,
            setpoint_max_pct=self.safety.alarms_cfg.h_pct,
            u_min_v=self.limits.u_min_v,
            u_max_v=self.limits.u_max_v,
            heartbeat_relay=str(self.relay.state) if self.relay else RelayState.OFF,
        )

    def request_stop(self, reason: str, exit_code: int = EXIT_OK) -> None:
        if self._stop is None:
            self._stop = (reason, exit_code)

    # --- events and modes ----------------------------------------------------------------------

    def _event(self, kind: str, message: str, **details: Any) -> None:
        if self._quiet and self._flood is not None and kind in _FLOOD_QUIET:
            self._flood[1] += 1  # summarised when the flood is over
            return
        self.publisher.event(self.t_s, kind, message, details)
        self._share()

    def _share(self) -> None:
        """The operator state for a console outside this process (every state change
        makes an event or is a command: called from those paths, never per cycle)."""
        self.publisher.share(self.setpoint_pct, self.manual_u_v, self.safety.active_alarms())

    def _set_mode(self, mode: Mode, why: str) -> None:
        if mode != self.mode:
            old, self.mode = self.mode, mode
            self._event("mode", f"{old} → {mode}: {why}", old=str(old), new=str(mode))

    def _trip(self, why: str) -> None:
        if self.mode != Mode.TRIPPED:
            self.trips += 1
            self._set_mode(Mode.TRIPPED, why)

    def _apply_setpoint(self, pct: float, source: str) -> None:
        refusal = self.safety.setpoint_refusal(pct)
        if refusal:
            self._event("operator", f"setpoint refused: {refusal}", source=source, value=pct)
            return
        old = self.setpoint_pct
        self.setpoint_pct = pct
        self.controller.path.set_target(pct_to_v(pct))
        self._event("setpoint", f"setpoint {old:g} → {pct:g} %", source=source, old=old, new=pct)

    def _apply_commands(self) -> None:
        commands = self.commands
        batch = commands.drain(COMMANDS_PER_CYCLE)
        if self._flood is None and len(batch) == COMMANDS_PER_CYCLE and not commands.empty():
            self._event(
                "operator",
                f"command flood: more than {COMMANDS_PER_CYCLE} commands in one cycle; "
                f"applying {COMMANDS_PER_CYCLE} a cycle, their events summarised at the end",
                per_cycle=COMMANDS_PER_CYCLE,
            )
            self._flood = [0, 0]
        self._quiet = self._flood is not None
        try:
            for cmd in batch:
                self._apply(cmd)
        finally:
            self._quiet = False
        if self._flood is not None:
            self._flood[0] += len(batch)
            if commands.empty():
                applied, quiet = self._flood
                self._flood = None
                self._event(
                    "operator",
                    f"command flood over: {applied} commands applied, {quiet} events left out; "
                    f"setpoint {self.setpoint_pct:g} %, mode {self.mode}",
                    applied=applied,
                    events_left_out=quiet,
                )
        self._share()  # a flood's commands log no events

    def _apply(self, cmd: Command) -> None:
        try:
            kind = CommandKind(cmd.kind)
        except ValueError:
            self._unknown(cmd)
            return
        if self.mode == Mode.TRIPPED and kind in _REFUSED_WHEN_TRIPPED:
            self._event(
                "operator", f"{kind} refused: TRIPPED, acknowledge first", source=cmd.source
            )
            return
        _HANDLERS[kind](self, cmd)

    def _unknown(self, cmd: Command) -> None:
        self._event("operator", f"unknown command {cmd.kind!r} ignored", source=cmd.source)

    def _on_setpoint(self, cmd: Command) -> None:
        value = _number(cmd.value)
        if value is None:
            self._refused(cmd)
        else:
            self._apply_setpoint(value, cmd.source)

    def _on_stop(self, cmd: Command) -> None:
        self._event("operator", "stop requested", source=cmd.source)
        self.request_stop(f"stopped by {cmd.source}")

    def _on_ack(self, cmd: Command) -> None:
        self._acknowledge(cmd.source)

    def _on_auto(self, cmd: Command) -> None:
        if self.mode == Mode.MANUAL:
            self.controller.request_bumpless()
            self._set_mode(Mode.AUTO, f"by {cmd.source}")

    def _on_manual(self, cmd: Command) -> None:
        # Checked before anything changes: a refused ``manual V`` (out of range, NaN, not a
        # number) leaves the mode and the output as they were, whichever source sent it.
        if cmd.value is None:
            self.manual_u_v = self.u_v  # bumpless: hold what the law last applied
        else:
            value = _number(cmd.value)
            if value is None:
                self._refused(cmd)
                return
            if not self._set_manual_output(value, cmd.source):
                return
        self._set_mode(Mode.MANUAL, f"by {cmd.source}")

    def _on_output(self, cmd: Command) -> None:
        value = _number(cmd.value)
        if value is None:
            self._refused(cmd)
        elif self.mode != Mode.MANUAL:
            self._event("operator", "output refused: not in MANUAL", source=cmd.source)
        else:
            self._set_manual_output(value, cmd.source)

    def _refused(self, cmd: Command) -> None:
        self._event(
            "operator",
            f"{cmd.kind} {cmd.value!r} refused: not a number",
            source=cmd.source,
        )

    def _on_controller(self, cmd: Command) -> None:
        if isinstance(cmd.value, str):
            self._switch_law(cmd.value, cmd.source)
        else:
            self._unknown(cmd)

    def _on_invalid(self, cmd: Command) -> None:
        # A bad console entry or command-file line: log the refusal.
        self._event("operator", f"refused: {cmd.value}", source=cmd.source)

    def _set_manual_output(self, u_v: float, src: str) -> bool:
        """The MANUAL output, if it is a finite value inside the limits; False (refused,
        logged, nothing changed) otherwise."""
        lo, hi = self.limits.u_min_v, self.limits.u_max_v
        if not (math.isfinite(u_v) and lo <= u_v <= hi):
            self._event(
                "operator", f"output {u_v:g} V refused: outside {lo:g}..{hi:g} V", source=src
            )
            return False
        self.manual_u_v = u_v
        self._event("operator", f"manual output {u_v:.3f} V", source=src, value=u_v)
        return True

    def _switch_law(self, name: str, src: str) -> None:
        old = self.controller.name
        if name == old:
            return
        if name not in LAWS:
            self._event("operator", f"unknown controller {name!r} refused", source=src)
            return
        try:
            self.controller.switch(name)
        except ConfigError as exc:
            self._event("operator", f"controller switch refused: {exc}", source=src)
            return
        self._event("controller", f"controller {old} → {name}", source=src, old=old, new=name)

    def _acknowledge(self, src: str) -> None:
        if self.mode != Mode.TRIPPED:
            self._event("operator", "acknowledged (nothing latched)", source=src)
            return
        cause = self.safety.trip_cause() or self._rearm_relay(src)
        if cause:
            self._event("operator", f"acknowledge refused: {cause}", source=src)
            return
        self.consecutive_misses = 0
        self.manual_u_v = 0.0
        self._set_mode(Mode.MANUAL, f"trip acknowledged by {src}; output 0 V until AUTO")

    # --- the loop ---------------------------------------------------------------------------------

    def run(self) -> RunResult:
        from tankctl.runtime import realtime

        reason, code = "finished", EXIT_OK
        rt_state = None
        switch_interval = sys.getswitchinterval()
        self._pid = os.getpid()
        try:
            if self.heartbeat is not None:
                self.heartbeat.beat(OPENING)  # the supervisor: from here the rig may be live
            self.rig.open()
            self._event("run", f"rig opened ({self.rig.description}), output 0 V")
            self.relay = relay = relay_of(self.rig)
            if relay is not None:
                self._event(
                    "run",
                    f"{relay.name}: one edge per cycle after the write, timeout "
                    f"{relay.timeout_s:g} s",
                    relay=str(relay.state),
                )
            self.publisher.start()
            if self.clock.realtime:
                # A log/console thread holding the GIL must hand it back within 100 µs
                # when the loop wakes (the default 5 ms would delay a cycle by that much).
                sys.setswitchinterval(1e-4)
            rt_state = realtime.enter(self.realtime)
            for note in rt_state.notes:
                self._event("run", note)
            with forkguard.guard(self._on_fork):
                reason, code = self._loop()
        except KeyboardInterrupt:
            reason, code = "interrupted (Ctrl-C)", EXIT_INTERRUPTED
        except TankctlError as exc:
            reason, code = f"fault: {exc}", exc.exit_code
            self._event("fault", reason)
        except Exception as exc:
            reason, code = f"fault: {type(exc).__name__}: {exc}", EXIT_FAULT
            self._event("fault", reason, traceback=traceback.format_exc())
        except BaseException as exc:  # SystemExit, GeneratorExit: a law's reset(), say
            reason, code = f"fault: {LawEndedError(self.controller.name, exc)}", EXIT_FAULT
            self._event("fault", reason)
        finally:
            if rt_state is not None:
                realtime.leave(rt_state)
            sys.setswitchinterval(switch_interval)
            code, reason = self._shutdown(code, reason)
        return RunResult(
            exit_code=code,
            reason=reason,
            samples=self.samples,
            misses=self.misses,
            dropped=self.publisher.dropped,
            final_level_pct=self.level_pct,
            final_mode=str(self.mode),
            trips=self.trips,
            lost=self.publisher.lost,
        )

    def _on_fork(self) -> None:
        """The law forked (tankctl.runtime.forkguard): the copy is gone; trip, now."""
        why = "the control law forked a process (ended at once: a law must not fork)"
        self._event("fault", why, law=self.controller.name)
        self._trip(why)

    def _shutdown(self, code: int, reason: str) -> tuple[int, str]:
        if os.getpid() != self._pid:
            # A copy forked past the fork guard (from C code): the exit path, the rig and the
            # log belong to the loop process, not to it.
            os._exit(EXIT_FAULT)
        if self._flood is not None:  # ended mid-flood: its summary still belongs in the log
            applied, quiet = self._flood
            self._flood = None
            self._event(
                "operator",
                f"command flood cut short by the end of the run: {applied} commands applied, "
                f"{quiet} events left out, {'more' if not self.commands.empty() else 'none'} "
                "waiting",
                applied=applied,
                events_left_out=quiet,
            )
        try:
            self.rig.safe()
            safe_note = "output 0 V"
        except Exception as exc:  # a dead device: say so, keep closing
            safe_note = f"could not write 0 V: {exc}"
            code = max(code, EXIT_FAULT)
        if self.heartbeat is not None:
            # The watchdog stops here: finishing the log may take longer than a cycle.
            self.heartbeat.done()
            self.heartbeat.close()
        if code == EXIT_OK and self.mode == Mode.TRIPPED:
            code, reason = EXIT_FAULT, f"{reason} while TRIPPED"
        self.mode = Mode.STOPPED
        self._event("mode", f"STOPPED: {reason}; {safe_note}", new="STOPPED", exit_code=code)
        try:
            self.rig.close()
        except Exception as exc:
            self._event("fault", f"closing the rig failed: {exc}")
        try:
            self.publisher.close()
        except TankctlError as exc:
            code = max(code, EXIT_FAULT)
            reason = reason if str(exc) in reason else f"{reason}; {exc}"
        if self.publisher.failed and code == EXIT_OK:
            code, reason = EXIT_FAULT, self.publisher.failed
        return code, reason

    def _loop(self) -> tuple[str, int]:
        # Hot path: everything it touches is bound to a local first (attribute and
        # enum lookups cost ~50 ns each, at 100 Hz lock-step they add up).
        clock, rig, ctl, safety, pub = (
            self.clock,
            self.rig,
            self.controller,
            self.safety,
            self.publisher,
        )
        perf = time.perf_counter_ns
        isfinite = math.isfinite
        sleep_until, now_ns = clock.sleep_until, clock.now_ns
        period_ns, period_s = self.period_ns, self.period_s
        lo, hi = self.limits.u_min_v, self.limits.u_max_v
        auto, manual, tripped = Mode.AUTO, Mode.MANUAL, Mode.TRIPPED
        ok, hold, fatal = Verdict.OK, Verdict.HOLD, Verdict.FATAL
        faults = self.faults
        law_faults = "law_error" in faults.kinds
        commands = self.commands
        setpoints = self.setpoints
        next_setpoint_s = setpoints[0][0] if setpoints else math.inf
        end_k = self.end_k if self.end_k is not None else math.inf
        beat = self.heartbeat.beat if self.heartbeat is not None else _no_beat
        relay_edge = self.relay.edge if self.relay is not None else _no_relay
        parent_gone = self.parent.gone if self.parent is not None else None
        # getppid is ~0.1 µs: every cycle in real time, every 64th in lock-step (µs cycles)
        parent_mask = 0 if clock.realtime else 63
        publish_us = 0.0
        k = 0
        last_k = -1
        start = now_ns()
        pub.wall0_ns = time.time_ns()  # log_time = this wall instant + k·period
        if isinstance(clock, RealTimeClock):
            pub.phase.lock(start, period_ns)
        self._event("run", "loop started", period_s=period_s)
        beat(LOOP_STARTED)
        while True:
            if self._stop is not None:
                return self._stop
            if parent_gone is not None and not k & parent_mask and parent_gone():
                return self._orphaned()
            if pub.failed is not None:
                self._event("fault", pub.failed)
                return pub.failed, EXIT_FAULT
            if k > end_k:
                return "finished", EXIT_OK
            deadline = start + k * period_ns
            sleep_until(deadline)
            late = now_ns() - deadline
            if late >= period_ns:
                k = self._missed(k, start)
                continue
            t_wake = perf()
            t_ns = deadline - start
            self.t_s = t_s = t_ns / 1e9
            dt_s = (k - last_k) * period_s if last_k >= 0 else period_s
            last_k = k

            reading = rig.read(t_ns)
            t_read = perf()

            if not commands.empty():
                self._apply_commands()
            if t_s >= next_setpoint_s:
                next_setpoint_s = self._profile_setpoints(t_s)

            verdict, why = safety.check(reading, t_s, self.u_v)
            if safety.events:
                for kind, message, details in safety.events:
                    self._event(kind, message, **details)
                safety.events.clear()
            if verdict is not ok:
                if verdict is fatal:
                    self._event("fault", why)
                    return why, EXIT_FAULT
                if verdict is not hold:
                    self._trip(why)

            level_v = reading.level_v
            u_raw = s = _NAN
            terms = NO_TERMS
            # A held (doubtful) reading never reaches the filter or the law.
            x = ctl.inputs(level_v, dt_s) if verdict is not hold and isfinite(level_v) else None
            r_v = x.r_v if x is not None else ctl.setpoint_v()
            mode = self.mode
            if mode is auto:
                if x is None:
                    u = self.u_v  # HOLD: keep the last output
                else:
                    try:
                        if law_faults and faults.active("law_error", t_s) is not None:
                            raise _LawFault("simulated law exception")
                        out = ctl.update(x, self.u_v)
                        u, u_raw, s = out
                        terms = law_terms(ctl.law)
                        if not isfinite(u_raw):
                            raise _LawFault(f"law output is not finite ({u_raw})")
                    except Exception as exc:
                        terms = NO_TERMS
                        self._event("fault", f"control law failed: {exc}", law=ctl.name)
                        self._trip(f"control law failed: {exc}")
                        u = 0.0
                    except KeyboardInterrupt:
                        raise
                    except BaseException as exc:  # sys.exit, GeneratorExit: end at 0 V here
                        raise LawEndedError(ctl.name, exc) from None
            elif mode is manual:
                u = self.manual_u_v
            else:
                u = 0.0
            u = clamp(u, lo, hi) if self.mode is not tripped else 0.0
            t_law = perf()

            rig.write(u)
            self.u_v = u
            if not relay_edge():  # the heartbeat: only after a successful write
                self._relay_dropped()
            beat(k)  # ~0.1 µs, counted in write_us: part of the output path
            t_write = perf()

            self.level_pct = level_pct = level_v * _PCT_PER_V
            self.samples += 1
            pub.sample(
                (
                    t_s,
                    k,
                    r_v * _PCT_PER_V,
                    level_pct,
                    level_v,
                    reading.ai_raw_v,
                    u,
                    u_raw,
                    s,
                    r_v - level_v,
                    self.mode,
                    ctl.name,
                    _STATUS_NAMES[reading.status],
                    late / 1000.0,
                    (t_write - t_wake) / 1000.0,
                    (t_read - t_wake) / 1000.0,
                    (t_law - t_read) / 1000.0,
                    (t_write - t_law) / 1000.0,
                    publish_us,
                    *terms,
                )
            )
            publish_us = (perf() - t_write) / 1000.0
            k += 1
            if self.consecutive_misses and now_ns() < start + k * period_ns:
                self.consecutive_misses = 0  # this cycle finished in time

    def _relay_dropped(self) -> None:
        """The relay cut the pump: trip (0 V now) so the law does not wind up against a
        dead pump. Logged once per drop; it stays latched until acknowledged."""
        relay = self.relay
        if relay is None or self._relay_down:
            return
        self._relay_down = True
        why = relay.drop_detail()
        at_s = dropped_at_s(relay)
        when = {"dropped_at_s": at_s} if math.isfinite(at_s) else {}
        self._event("fault", why, relay=str(RelayState.DROPPED), relay_name=relay.name, **when)
        self._trip(why)
        self.rig.safe()
        self.u_v = 0.0

    def _rearm_relay(self, src: str) -> str | None:
        """Acknowledging a relay drop re-arms it; why not, if it does not hold again."""
        relay = self.relay
        if relay is None or not self._relay_down:
            return None
        refusal = relay.rearm()
        if refusal is not None:
            return refusal
        self._relay_down = False
        self._event("operator", f"{relay.name} re-armed by {src}", relay=str(relay.state))
        return None

    def _orphaned(self) -> tuple[str, int]:
        assert self.parent is not None
        why = self.parent.why()
        self._event("fault", why, supervisor_pid=self.parent.pid)
        return why, EXIT_FAULT

    def _missed(self, k: int, start: int) -> int:
        """Deadline k passed a full period ago: count the misses, return the next future k
        (the loop waits for it: no burst of catch-up cycles)."""
        now = self.clock.now_ns() - start
        self.t_s = now / 1e9  # the events below happen now, not at the last cycle's deadline
        nxt = now // self.period_ns + 1
        skipped = nxt - k
        self.misses += skipped
        self.consecutive_misses += skipped
        self._event("overrun", f"{skipped} deadline(s) missed", missed=skipped, k=nxt)
        if self.consecutive_misses >= self.max_consecutive_misses and self.mode != Mode.TRIPPED:
            self._trip(f"{self.consecutive_misses} consecutive missed deadlines")
            self.rig.safe()  # now, not after the next (slow) read
            self.u_v = 0.0
        return nxt

    def _profile_setpoints(self, t_s: float) -> float:
        """Apply the profile's setpoint changes due by t_s; return the time of the next one."""
        setpoints = self.setpoints
        while self._next_setpoint < len(setpoints) and setpoints[self._next_setpoint][0] <= t_s:
            self._apply_setpoint(setpoints[self._next_setpoint][1], "profile")
            self._next_setpoint += 1
        i = self._next_setpoint
        return setpoints[i][0] if i < len(setpoints) else math.inf


_HANDLERS: dict[CommandKind, Callable[[Runtime, Command], None]] = {
    CommandKind.SETPOINT: Runtime._on_setpoint,
    CommandKind.AUTO: Runtime._on_auto,
    CommandKind.MANUAL: Runtime._on_manual,
    CommandKind.OUTPUT: Runtime._on_output,
    CommandKind.CONTROLLER: Runtime._on_controller,
    CommandKind.ACK: Runtime._on_ack,
    CommandKind.STOP: Runtime._on_stop,
    CommandKind.INVALID: Runtime._on_invalid,
}
"""What each operator action does: one handler per kind (the loop's only dispatch)."""
