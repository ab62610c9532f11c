"""The screen half of ``tankctl run``: start the run with its view (operator console or
plain status lines), the Foxglove stream and the command file; print the summary."""

from __future__ import annotations

import functools
import os
import socket
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from tankctl.cli.statuslines import StatusLines, format_status, lateness_text
from tankctl.core.errors import UsageError
from tankctl.core.provenance import __version__
from tankctl.log.writerprocess import RingPublisher, WriterView
from tankctl.runtime.assembly import build_runtime, install_signals, make_rig
from tankctl.runtime.clock import make_clock
from tankctl.runtime.loop import RunResult, Runtime
from tankctl.runtime.plan import RunPlan

if TYPE_CHECKING:
    from tankctl.console.live import ConsoleDriver
    from tankctl.console.writerconsole import LoopSide

__all__ = ["StatusLines", "execute", "format_status", "lateness_text", "status_line", "summary"]


class StatusPrinter:
    """Plain status lines about once a second, from the latest sample, off the loop thread."""

    def __init__(
        self,
        runtime: Runtime,
        interval_s: float,
        out: Callable[[str], None],
        speed: float = 1.0,
    ):
        self.runtime = runtime
        self.interval_s = interval_s
        self.out = out
        self.speed = speed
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
            line = status_line(self.runtime, self.speed)
            if line:
                self.out(line)


def status_line(runtime: Runtime, speed: float = 1.0) -> str:
    st = runtime.status()
    if st.sample is None:
        return ""
    return format_status(st.sample, st.stats, st.misses, st.dropped, speed)


def summary(plan: RunPlan, runtime: Runtime, result: RunResult) -> str:
    size = ""
    if plan.log_path is not None:
        try:
            size = f" ({plan.log_path.stat().st_size / 1024:.0f} KiB)"
        except FileNotFoundError:
            size = " (gone: deleted during the run)"
        except OSError as exc:
            size = f" ({exc.strerror or exc})"
    return "\n".join(
        [
            f"run ended: {result.reason} (exit {result.exit_code})",
            f"  samples {result.samples}  missed deadlines {result.misses}"
            f"  dropped {result.dropped}  lost {result.lost}  trips {result.trips}",
            f"  final level {result.final_level_pct:.2f} %  setpoint {runtime.setpoint_pct:g} %"
            f"  mode {result.final_mode}",
            f"  log {plan.log_path}{size}" if plan.log_path else "  log: none",
            *next_steps(plan.log_path),
        ]
    )


def next_steps(log_path: Path | None) -> list[str]:
    """What to run next on the log (the commands, ready to paste)."""
    if log_path is None or not log_path.exists():
        return []
    return [
        f"  next: tankctl analyze {log_path}   (metrics)",
        f"        tankctl plot {log_path}      (figure; needs matplotlib)",
        f"        tankctl export {log_path} --csv",
    ]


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
    clock = make_clock(plan.speed)
    rig = make_rig(plan, clock)  # not opened: its description for the first line
    if not console:
        # The first line before the log or a process exists: standard output that cannot
        # be written (> /dev/full) is one line and exit 2, with nothing left behind.
        try:
            _status_header(plan, rig.description)
        except OSError as exc:
            raise UsageError(f"standard output: cannot write: {exc.strerror or exc}") from None
    # Real time: the log writer, the status lines or the console, the command reader and
    # the Foxglove stream are processes of their own (docs/architecture.md); the loop's
    # process keeps the loop alone. Lock-step (--speed max) runs inline: no deadlines.
    stream = relay = None
    if foxglove is not None:
        if clock.realtime:
            from tankctl.console.foxglovebeside import bind_relay

            relay = bind_relay(*foxglove)  # a bad address fails here, before the log and rig
        else:
            from tankctl.console.foxglove import FoxgloveStream

            stream = FoxgloveStream(host=foxglove[0], port=foxglove[1], gains_name=plan.gains.name)
            stream.open()
    keys = False
    if console:
        from tankctl.console.terminal import keys_possible

        keys = keys_possible()
    lines = StatusLines(plan.run.status_interval_s, plan.speed)
    try:
        beside = functools.partial(_beside, plan, console, keys, lines, relay, rig.description)
        file_feed = None
        if commands_path is not None:
            from tankctl.console.commandfile import CommandFile

            file_feed = functools.partial(CommandFile, commands_path, wait_for_room=False)
        runtime, _ = build_runtime(
            plan,
            clock=clock,
            rig=rig,
            log_process=True,
            beside=beside,
            command_feed=file_feed,
        )
    except BaseException:
        if stream is not None:
            stream.stop()
        raise
    finally:
        address = None
        if relay is not None:
            address = _relay_address(relay)
            relay.close()  # the writer process has its own copy now
    if stream is not None:
        stream.runtime = runtime
    if isinstance(runtime.publisher, RingPublisher):
        # The writer's interpreter start (~0.2 s of CPU, imports) before the first cycle,
        # not beside it: a new process often starts on its parent's CPU, and measured at
        # 1 kHz on 2 CPUs it cost the first cycles ~1 % missed deadlines when they ran
        # together (docs/performance.md). With --foxglove the stream then serves before
        # the first cycle too, as a viewer connecting at the printed address expects.
        runtime.publisher.wait_started()
    restore = install_signals(runtime)
    if stream is not None:
        address = f"foxglove ws://{stream.host}:{stream.bound_port}"
    notes = (address,) if address else ()
    in_writer = isinstance(runtime.publisher, RingPublisher)
    view: ConsoleDriver | StatusPrinter | StatusLines | LoopSide
    if console and in_writer:
        from tankctl.console.writerconsole import LoopSide

        view = LoopSide(runtime, keys)
    elif console:
        view = _console_view(plan, runtime, notes, keys)
    else:
        view = _status_view(plan, runtime)
        if in_writer:
            view = lines
    feed = None
    if commands_path is not None and not isinstance(runtime.publisher, RingPublisher):
        from tankctl.console.commandfile import CommandFile

        feed = CommandFile(commands_path, runtime.commands)  # a thread here, as before
    try:
        if feed is not None:
            feed.start()
        if stream is not None:
            stream.start()
        if address is not None and not console:
            print(address, flush=True)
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
        if runtime.parent is not None and runtime.parent.gone():
            _remove_supervisor_files(plan, runtime.parent.pid)
    farewell = getattr(view, "farewell", None)
    try:
        if farewell is not None:
            print(farewell(), flush=True)
        print(summary(plan, runtime, result), file=sys.stdout, flush=True)
    except OSError:
        pass  # the terminal is gone (hangup): the run itself ended safely and is logged
    return result.exit_code


def _remove_supervisor_files(plan: RunPlan, supervisor_pid: int) -> None:
    """The supervisor died: its heartbeat and temp register (named for its pid) would
    leak; the loop is the last one that knows them. A ``--sim-ao`` file of the user's
    stays."""
    from tankctl.runtime.supervisor import owner_pid

    for path in (plan.heartbeat_path, plan.sim_ao_path):
        if path is not None and owner_pid(path) == supervisor_pid:
            path.unlink(missing_ok=True)


def _status_header(plan: RunPlan, description: str) -> None:
    print(
        f"tankctl {__version__}: {description} · {plan.run.controller} "
        f"(gains {plan.gains.name})"
        f"{' · Smith predictor' if plan.predictor is not None else ''}"
        f" · period {plan.run.period_s:g} s · speed {plan.run.speed} · "
        f"log {plan.log_path}",
        flush=True,
    )


def _status_view(plan: RunPlan, runtime: Runtime) -> StatusPrinter:
    return StatusPrinter(
        runtime, plan.run.status_interval_s, lambda line: print(line, flush=True), plan.speed
    )


def _beside(
    plan: RunPlan,
    console: bool,
    keys: bool,
    lines: StatusLines,
    relay: socket.socket | None,
    description: str,
    runtime: Runtime,
) -> WriterView:
    """What runs in the log writer process beside the log: the console or the status
    lines, with the Foxglove stream around it when asked for."""
    notes = () if relay is None else (_relay_address(relay),)
    view: WriterView = _writer_console(plan, keys, runtime, notes) if console else lines
    if relay is None:
        return view
    from tankctl.console.foxglovebeside import FoxgloveBeside, FoxgloveSpec

    spec = FoxgloveSpec(
        host=relay.getsockname()[0],
        port=_port_of(relay),
        sock_token=relay.fileno(),
        family=int(relay.family),
        gains_name=plan.gains.name,
        backend=plan.rig.hardware.backend,
        description=description,
    )
    return FoxgloveBeside(view, spec, relay)


def _port_of(sock: socket.socket) -> int:
    return int(sock.getsockname()[1])


def _relay_address(relay: socket.socket) -> str:
    """The line a viewer connects to: the relay's bound address (one place for the
    status lines and the console's note)."""
    host = str(relay.getsockname()[0])
    return f"foxglove ws://{f'[{host}]' if ':' in host else host}:{_port_of(relay)}"


def _writer_console(
    plan: RunPlan, keys: bool, runtime: Runtime, notes: tuple[str, ...] = ()
) -> WriterView:
    """The console's snapshots, made in the log writer process; its keys read in the view
    process that draws them, into the run's command ring."""
    from tankctl.console.snapshot import static_from
    from tankctl.console.viewkeys import KeysSpec
    from tankctl.console.writerconsole import WriterConsole

    static = static_from(runtime, plan.gains.name, str(plan.log_path or ""), plan.speed, notes)
    spec = None
    block = getattr(runtime.publisher, "rings", None)
    if keys and block is not None and block.block is not None:
        fd = -1 if sys.platform == "win32" else sys.stdin.fileno()  # Windows: msvcrt
        spec = KeysSpec(fd, block.block.name, block.block.size, os.getpid())
    return WriterConsole(static, runtime.controller.gains, keys=spec)


def _console_view(
    plan: RunPlan, runtime: Runtime, notes: tuple[str, ...], keys: bool
) -> ConsoleDriver:
    from tankctl.console import live
    from tankctl.console.snapshot import static_from

    static = static_from(runtime, plan.gains.name, str(plan.log_path or ""), plan.speed, notes)
    from tankctl.console.view import ViewProcess

    # Frames are drawn by a separate process: rendering in this interpreter measurably
    # delayed the loop (docs/performance.md, "Loop lateness with the console on and off").
    return live.ConsoleDriver(runtime, static, keys=keys, view=ViewProcess())
