"""From a run plan to a runtime ready to run: build the rig, the log, the law and the
loop, and the signal handlers that stop it safely (0 V on every exit path).

The screen half of a run (console, status lines, summary) is ``tankctl.cli.session``."""

from __future__ import annotations

import datetime as dt
import os
import platform
import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path
from types import FrameType

from tankctl.config import SimHardware, typedload
from tankctl.core.errors import EXIT_FAULT, EXIT_INTERRUPTED, LogPathError, UsageError
from tankctl.core.provenance import __version__, git_commit
from tankctl.core.units import s_to_ns
from tankctl.hal import Rig
from tankctl.hal.sim.faults import FaultSet
from tankctl.laws.user import is_user_law
from tankctl.log.writer import LogSink, Publisher, RunLog
from tankctl.log.writerprocess import CommandFeedFactory, RingPublisher, WriterView
from tankctl.runtime.clock import Clock, make_clock
from tankctl.runtime.heartbeat import Heartbeat, HeartbeatError
from tankctl.runtime.loop import Commands, Runtime
from tankctl.runtime.parentwatch import ParentWatch, death_signal
from tankctl.runtime.plan import RunPlan, plan_run

__all__ = ["RunPlan", "build_runtime", "install_signals", "make_rig", "plan_run"]


def make_rig(plan: RunPlan, clock: Clock) -> Rig:
    hw = plan.rig.hardware
    if isinstance(hw, SimHardware):
        from tankctl.hal.sim.rig import SimRig

        disturbances = plan.profile.disturbances if plan.profile else ()
        loads = plan.profile.loads if plan.profile else ()
        valves = plan.profile.valves if plan.profile else ()
        return SimRig(
            plan.rig,
            plan.run.period_s,
            plant=plan.plant,
            faults=FaultSet(plan.faults, disturbances, loads),
            spend=clock.spend,
            seed=plan.seed,
            output_register=plan.sim_ao_path,
            valves=[(v.t_s, v.outflow_factor) for v in valves],
            clock=clock.now_ns,
            speed=plan.speed,
        )
    from tankctl.hal.daqmx.driver import load_driver
    from tankctl.hal.daqmx.rig import DaqmxRig

    # Loaded here, before the log file exists: no driver is one line and exit 2.
    return DaqmxRig(plan.rig, load_driver())


def run_metadata(plan: RunPlan, rig: Rig, start_utc: str) -> dict[str, str]:
    import json

    law = plan.run.controller
    return {
        "tankctl_version": __version__,
        "git_commit": git_commit(),
        "controller": law,
        "gains": plan.gains.name,
        "gains_file": str(plan.gains_path or ""),
        "gains_values": json.dumps(
            {"user_law": law} if is_user_law(law) else typedload.to_plain(plan.gains.for_law(law))
        ),
        "law_model": json.dumps(typedload.to_plain(plan.gains.model)),
        "predictor": json.dumps(typedload.to_plain(plan.predictor)),
        "backend": plan.backend,
        "rig": plan.rig.name,
        "rig_description": rig.description,
        "period_s": repr(plan.run.period_s),
        "speed": plan.run.speed,
        "profile": plan.profile.name if plan.profile else "",
        "host": platform.node(),
        # The process that runs the loop: a reader following the log while it is written
        # (tankctl.follow) tells a writer gone from one that is only quiet.
        "pid": str(os.getpid()),
        "python": platform.python_version(),
        "start_utc": start_utc,
    }


def build_runtime(
    plan: RunPlan,
    *,
    clock: Clock | None = None,
    commands: Commands | None = None,
    rig: Rig | None = None,
    log_process: bool = False,
    beside: Callable[[Runtime], WriterView] | None = None,
    command_feed: CommandFeedFactory | None = None,
) -> tuple[Runtime, RunLog | None]:
    """Everything but opening the rig. The log file is created here (before the rig).

    ``log_process``: in a real-time run, write the log from a separate process fed by
    shared-memory rings (``log.writerprocess``; a started interpreter, on every OS),
    with or without a log file. ``beside``: makes what runs there beside the log from
    the runtime (the status lines, the operator console, the Foxglove stream;
    ``runtime.publisher`` is then a ``RingPublisher``). ``command_feed``: the command
    file, polled by its own process. Their commands reach the loop through the
    command rings. The processes start once the runtime is built, before the rig is
    opened."""
    import yaml

    from tankctl.core.units import pct_to_v
    from tankctl.runtime.controller import Controller
    from tankctl.runtime.safety import SafetyMonitor

    clock = clock or make_clock(plan.speed)
    rig = rig or make_rig(plan, clock)
    wall0 = time.time_ns()
    start_utc = dt.datetime.fromtimestamp(wall0 / 1e9, dt.UTC).isoformat()
    log = None
    if plan.log_path is not None:
        log = RunLog(plan.log_path, library=f"tankctl {__version__}")
        try:
            log.metadata("run", run_metadata(plan, rig, start_utc))
            log.attach(
                "config.yaml",
                "application/yaml",
                yaml.dump(
                    plan.resolved(), Dumper=_no_alias_dumper(), sort_keys=False, allow_unicode=True
                ).encode(),
                wall0,
            )
            log.flush()  # on disk now: a full file system is found here, before the rig
        except OSError as exc:
            _discard(log)
            raise LogPathError(
                f"--log {plan.log_path}: cannot write the log: {exc.strerror or exc}"
            ) from None
    run = plan.run
    controller = Controller(
        plan.gains,
        plan.rig.output,
        run.controller,
        setpoint_tau_s=run.setpoint_filter_tau_s,
        setpoint_ramp_v_per_s=pct_to_v(run.setpoint_ramp_pct_per_s),
        predictor=plan.predictor,
        period_s=run.period_s,
    )
    publisher: LogSink
    ring: RingPublisher | None = None
    if log_process and clock.realtime:
        try:
            publisher = ring = RingPublisher(
                log,
                wall0_ns=wall0,
                period_ns=s_to_ns(run.period_s),
                capacity=run.queue_capacity,
                interval_s=run.writer_interval_s,
                chunk_interval_s=run.chunk_interval_s,
                realtime=run.realtime,
                start_writer=False,
            )
        except BaseException:
            if log is not None:
                _discard(log)
            raise
        if (command_feed is not None or beside is not None) and commands is None:
            from tankctl.runtime.commandring import RingCommands

            commands = RingCommands(ring.rings)
    else:
        publisher = Publisher(
            log,
            wall0_ns=wall0,
            period_ns=s_to_ns(run.period_s),
            capacity=run.queue_capacity,
            threaded=clock.realtime,
            interval_s=run.writer_interval_s,
            chunk_interval_s=run.chunk_interval_s,
        )
    runtime = Runtime(
        rig=rig,
        clock=clock,
        controller=controller,
        safety=SafetyMonitor(plan.rig),
        publisher=publisher,
        limits=plan.rig.output,
        period_s=run.period_s,
        duration_s=plan.duration_s,
        setpoints=plan.setpoints,
        faults=FaultSet(plan.faults),
        commands=commands,
        max_consecutive_misses=run.max_consecutive_misses,
        realtime=run.realtime,
        heartbeat=_attach_heartbeat(plan.heartbeat_path),
        parent=None if plan.supervisor_pid is None else ParentWatch(plan.supervisor_pid),
    )
    if ring is not None:
        ring.share(runtime.setpoint_pct, runtime.manual_u_v, ())  # before the first change
        try:
            ring.spawn(beside(runtime) if beside is not None else None, command_feed)
        except BaseException:
            ring.abandon()
            if log is not None:
                _discard(log)
            raise
    return runtime, log


def _discard(log: RunLog) -> None:
    """A log that could not even take its header: closed and removed (no stub left)."""
    import contextlib

    with contextlib.suppress(Exception):
        log.close_here()
    with contextlib.suppress(OSError):
        log.path.unlink()


def _no_alias_dumper() -> type:
    import yaml

    class NoAliases(yaml.SafeDumper):
        """The log's config.yaml is read back by a parser that refuses aliases (an
        alias bomb is a few hundred bytes): a value used twice is written out twice."""

        def ignore_aliases(self, data: object) -> bool:
            return True

    return NoAliases


def _attach_heartbeat(path: Path | None) -> Heartbeat | None:
    if path is None:
        return None
    try:
        return Heartbeat.attach(path)
    except HeartbeatError as exc:
        raise UsageError(f"--heartbeat: {exc}") from None


def install_signals(runtime: Runtime) -> Callable[[], None]:
    """SIGINT/SIGTERM/SIGHUP ask the loop to stop (0 V, log finished); a second Ctrl-C is
    immediate. SIGHUP (terminal or SSH session closed) would otherwise end the process
    without its exit path."""
    state = {"sigint": 0}

    def on_sigint(signum: int, frame: FrameType | None) -> None:
        state["sigint"] += 1
        if state["sigint"] > 1:
            raise KeyboardInterrupt
        runtime.request_stop("interrupted (Ctrl-C)", EXIT_INTERRUPTED)

    def on_parent_death(signum: int, frame: FrameType | None) -> None:
        parent = runtime.parent
        if parent is not None and parent.gone():  # PR_SET_PDEATHSIG: the supervisor died
            runtime.request_stop(parent.why(), EXIT_FAULT)

    def on_sigterm(signum: int, frame: FrameType | None) -> None:
        name = "hang-up (SIGHUP)" if signum == getattr(signal, "SIGHUP", None) else "SIGTERM"
        runtime.request_stop(f"terminated ({name})", EXIT_INTERRUPTED)

    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    old = [(signal.SIGINT, signal.signal(signal.SIGINT, on_sigint))]
    for name in ("SIGTERM", "SIGHUP"):
        signum = getattr(signal, name, None)
        if signum is not None:
            old.append((signum, signal.signal(signum, on_sigterm)))
    death = death_signal()
    if runtime.parent is not None and death is not None:
        old.append((signal.Signals(death), signal.signal(death, on_parent_death)))

    def restore() -> None:
        for signum, handler in old:
            signal.signal(signum, handler)

    return restore
