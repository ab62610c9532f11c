"""From a run plan to a running loop: build the rig, log, laws and runtime; run it
with signal handling and plain status lines; always end at 0 V."""

from __future__ import annotations

import datetime as dt
import platform
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

from tankctl import __version__, typedload
from tankctl.clock import Clock, make_clock
from tankctl.config import SimHardware
from tankctl.errors import EXIT_INTERRUPTED, UsageError
from tankctl.hal import Rig
from tankctl.hal.faults import FaultSet
from tankctl.heartbeat import Heartbeat, HeartbeatError
from tankctl.log.writer import Publisher, RunLog
from tankctl.plan import RunPlan, plan_run
from tankctl.runtime import Commands, RunResult, Runtime

if TYPE_CHECKING:
    from tankctl.console.live import ConsoleDriver

__all__ = ["RunPlan", "build_runtime", "execute", "make_rig", "plan_run"]


def make_rig(plan: RunPlan, clock: Clock) -> Rig:
    hw = plan.rig.hardware
    if isinstance(hw, SimHardware):
        from tankctl.hal.sim import SimRig

        disturbances = plan.profile.disturbances if plan.profile else ()
        loads = plan.profile.loads if plan.profile else ()
        return SimRig(
            plan.rig,
            plan.run.period_s,
            plant=plan.plant,
            faults=FaultSet(plan.faults, disturbances, loads),
            spend=clock.spend,
            seed=plan.seed,
            output_register=plan.sim_ao_path,
        )
    from tankctl.hal.daqmx import DaqmxRig
    from tankctl.hal.daqmx_driver import load_driver

    # Loaded here, before the log file exists: no driver is one line and exit 2.
    return DaqmxRig(plan.rig, load_driver())


def git_commit() -> str:
    root = Path(__file__).resolve().parent.parent
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=2,
            check=False,
        )
        return out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def run_metadata(plan: RunPlan, rig: Rig, start_utc: str) -> dict[str, str]:
    import json

    law = plan.run.controller
    return {
        "tankctl_version": __version__,
        "git_commit": git_commit(),
        "controller": law,
        "gains": plan.gains.name,
        "gains_file": str(plan.gains_path or ""),
        "gains_values": json.dumps(typedload.to_plain(plan.gains.for_law(law))),
        "law_model": json.dumps(typedload.to_plain(plan.gains.model)),
        "predictor": json.dumps(typedload.to_plain(plan.predictor)),
        "backend": plan.backend,
        "rig": plan.rig.name,
        "rig_description": rig.description,
        "period_s": repr(plan.run.period_s),
        "speed": plan.run.speed,
        "profile": plan.profile.name if plan.profile else "",
        "host": platform.node(),
        "python": platform.python_version(),
        "start_utc": start_utc,
    }


def build_runtime(
    plan: RunPlan,
    *,
    clock: Clock | None = None,
    commands: Commands | None = None,
    rig: Rig | None = None,
) -> tuple[Runtime, RunLog | None]:
    """Everything but opening the rig. The log file is created here (before the rig)."""
    import yaml

    from tankctl.controller import Controller
    from tankctl.safety import SafetyMonitor
    from tankctl.units import pct_to_v

    clock = clock or make_clock(plan.speed)
    rig = rig or make_rig(plan, clock)
    wall0 = time.time_ns()
    start_utc = dt.datetime.fromtimestamp(wall0 / 1e9, dt.UTC).isoformat()
    log = None
    if plan.log_path is not None:
        log = RunLog(plan.log_path, library=f"tankctl {__version__}")
        log.metadata("run", run_metadata(plan, rig, start_utc))
        log.attach(
            "config.yaml",
            "application/yaml",
            yaml.safe_dump(plan.resolved(), sort_keys=False, allow_unicode=True).encode(),
            wall0,
        )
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
    controller.path.set_target(pct_to_v(plan.setpoints[0][1]))
    publisher = Publisher(
        log,
        wall0_ns=wall0,
        period_ns=round(run.period_s * 1e9),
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
    )
    return runtime, log


def _attach_heartbeat(path: Path | None) -> Heartbeat | None:
    if path is None:
        return None
    try:
        return Heartbeat.attach(path)
    except HeartbeatError as exc:
        raise UsageError(f"--heartbeat: {exc}") from None


class StatusPrinter:
    """Plain status lines about once a second, from the latest sample, off the loop thread."""

    def __init__(self, runtime: Runtime, interval_s: float, out: Callable[[str], None]):
        self.runtime = runtime
        self.interval_s = interval_s
        self.out = out
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="tankctl-status", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)

    def _run(self) -> None:
        phase = self.runtime.publisher.phase
        while not self._stop.wait(phase.delay_s(self.interval_s)):
            line = status_line(self.runtime)
            if line:
                self.out(line)


def status_line(runtime: Runtime) -> str:
    s = runtime.publisher.latest
    if s is None:
        return ""
    stats = runtime.publisher.latest_stats
    if stats is not None and stats.lateness_us.max is not None:
        p = stats.lateness_us
        late = f"late p50/p99/max {p.p50:.0f}/{p.p99:.0f}/{p.max:.0f} µs"
    else:
        late = f"late {s[13]:.0f} µs"
    return (
        f"t={s[0]:8.1f} s  level {s[3]:6.2f} %  sp {s[2]:6.2f} %  u {s[6]:5.3f} V  "
        f"{s[10]:<7} {s[11]:<5} {late}  misses {runtime.misses}  "
        f"dropped {runtime.publisher.dropped}"
    )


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

    def restore() -> None:
        for signum, handler in old:
            signal.signal(signum, handler)

    return restore


def summary(plan: RunPlan, runtime: Runtime, result: RunResult) -> str:
    size = ""
    if plan.log_path is not None and plan.log_path.exists():
        size = f" ({plan.log_path.stat().st_size / 1024:.0f} KiB)"
    return "\n".join(
        [
            f"run ended: {result.reason} (exit {result.exit_code})",
            f"  samples {result.samples}  missed deadlines {result.misses}"
            f"  dropped {result.dropped}  trips {result.trips}",
            f"  final level {result.final_level_pct:.2f} %  setpoint {runtime.setpoint_pct:g} %"
            f"  mode {result.final_mode}",
            f"  log {plan.log_path}{size}" if plan.log_path else "  log: none",
        ]
    )


def execute(
    plan: RunPlan,
    *,
    console: bool = False,
    commands_path: Path | None = None,
    foxglove: tuple[str, int] | None = None,
) -> int:
    """Run the plan. ``console``: the operator console (the caller checked there is a
    terminal); otherwise plain status lines. ``commands_path``: a file or FIFO of
    operator command lines (tankctl.console.commandfile). ``foxglove``: (host, port)
    to stream the topics live (tankctl.console.foxglove)."""
    stream = None
    if foxglove is not None:
        from tankctl.console.foxglove import FoxgloveStream

        stream = FoxgloveStream(host=foxglove[0], port=foxglove[1])
        stream.open()  # a bad address fails here, before the log and the rig
    try:
        runtime, _ = build_runtime(plan)
    except BaseException:
        if stream is not None:
            stream.stop()
        raise
    if stream is not None:
        stream.runtime = runtime
    restore = install_signals(runtime)
    notes = (f"foxglove ws://{stream.host}:{stream.bound_port}",) if stream else ()
    view = _console_view(plan, runtime, notes) if console else _status_view(plan, runtime)
    feed = None
    if commands_path is not None:
        from tankctl.console.commandfile import CommandFile

        feed = CommandFile(commands_path, runtime.commands)
    try:
        if feed is not None:
            feed.start()
        if stream is not None:
            stream.start()
            if not console:
                print(f"foxglove ws://{stream.host}:{stream.bound_port}", flush=True)
        view.start()
        # Which view the operator had is part of the record (and of loop-timing figures).
        runtime.publisher.event(0.0, "run", "console on" if console else "status lines")
        result = runtime.run()
    finally:
        view.stop()
        if feed is not None:
            feed.stop()
        if stream is not None:
            stream.stop()
        restore()
    farewell = getattr(view, "farewell", None)
    try:
        if farewell is not None:
            print(farewell(), flush=True)
        print(summary(plan, runtime, result), file=sys.stdout, flush=True)
    except OSError:
        pass  # the terminal is gone (hangup): the run itself ended safely and is logged
    return result.exit_code


def _status_view(plan: RunPlan, runtime: Runtime) -> StatusPrinter:
    print(
        f"tankctl {__version__}: {runtime.rig.description} · {plan.run.controller} "
        f"(gains {plan.gains.name})"
        f"{' · Smith predictor' if plan.predictor is not None else ''}"
        f" · period {plan.run.period_s:g} s · speed {plan.run.speed} · "
        f"log {plan.log_path}",
        flush=True,
    )
    return StatusPrinter(runtime, plan.run.status_interval_s, lambda line: print(line, flush=True))


def _console_view(plan: RunPlan, runtime: Runtime, notes: tuple[str, ...]) -> ConsoleDriver:
    from tankctl.console import live
    from tankctl.console.snapshot import static_from
    from tankctl.console.terminal import keys_possible

    static = static_from(runtime, plan.gains.name, str(plan.log_path or ""), plan.speed, notes)
    from tankctl.console.view import ViewProcess

    # Frames are drawn by a separate process: rendering in this interpreter measurably
    # delayed the loop (README, "Loop lateness with the console on and off").
    return live.ConsoleDriver(runtime, static, keys=keys_possible(), view=ViewProcess())
