"""``tankctl run``: the control loop."""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tankctl.core.names import LAWS
from tankctl.runtime.flags import RUN_FLAGS, RunFlag


class DefaultsFromCode(argparse.HelpFormatter):
    """Fills ``{run.FIELD}`` in a flag's help with the code's default (``RunConfig``) when
    help is printed: the help states the values the code uses, and building the parser
    (every command line) does not import the config package."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = super()._get_help_string(action)
        if text is None or "{run." not in text:
            return text
        from tankctl.config.run import RunConfig

        return text.format(run=RunConfig())


if TYPE_CHECKING:
    from tankctl.runtime.plan import RunPlan


def ascii_number(text: str) -> float:
    """float() for a flag, ASCII only: float() also takes '٣٠' and '３０'."""
    if not text.isascii():
        raise argparse.ArgumentTypeError(f"expected a number in ASCII digits, got {text!r}")
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def ascii_int(text: str) -> int:
    if not (text.isascii() and text.lstrip("+-").isdigit()) or len(text) > 40:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}")
    return int(text)


def _add(p: argparse.ArgumentParser, flag: RunFlag) -> None:
    """One flag of the table (tankctl/runtime/flags.py) on the parser."""
    if flag.kind == "switch":
        p.add_argument(flag.flag, dest=flag.key, action="store_true", help=flag.help)
        return
    text = flag.help.replace("{laws}", ", ".join(LAWS))
    kinds: dict[str, Callable[[str], Any]] = {"number": ascii_number, "integer": ascii_int}
    convert = kinds.get(flag.kind, str)
    p.add_argument(flag.flag, dest=flag.key, type=convert, metavar=flag.metavar, help=text)


def register(sub: Any) -> None:
    from tankctl.core.names import FAULT_HELP

    faults = "; ".join(f"{k}: {v}" for k, v in FAULT_HELP.items())
    p = sub.add_parser(
        "run",
        help="run the control loop",
        description="Run the control loop on the virtual tank (default) or the rig. "
        "Every sample is logged to MCAP.",
        epilog="Exit codes: 0 done, 1 runtime fault, 2 usage or config error, 130 interrupted.",
        formatter_class=DefaultsFromCode,
    )
    for flag in RUN_FLAGS:
        _add(p, flag)
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="KIND@T[:D][=V]",
        help=f"inject a sim fault at T s for D s (repeatable). Kinds: {faults}",
    )
    p.add_argument(
        "--no-console",
        action="store_true",
        help="plain status lines instead of the operator console (the console is the "
        "default when stdout is a terminal)",
    )
    p.add_argument(
        "--commands",
        metavar="PATH",
        help="read operator commands, one a line, from a FIFO or a file (tailed from its "
        "end; created if missing): setpoint PCT, manual [V], output V, auto, "
        "controller NAME, ack, stop",
    )
    p.add_argument(
        "--foxglove",
        nargs="?",
        const="127.0.0.1:8765",
        metavar="[HOST:]PORT",
        help="stream the topics live to Foxglove over a WebSocket (foxglove-sdk); "
        "default 127.0.0.1:8765",
    )
    p.add_argument(
        "--no-supervisor",
        action="store_true",
        help="run the loop in this process, without the supervisor that drives 0 V if the "
        "loop process is killed (for tests and embedding)",
    )
    # Internal: the supervisor's hung-loop watchdog file, for a loop it starts as a new
    # interpreter (a forked loop gets it directly).
    p.add_argument("--heartbeat", metavar="PATH", help=argparse.SUPPRESS)
    # Internal: the supervisor's pid, for a loop started as a new interpreter; it stops at
    # 0 V if that process ends.
    p.add_argument("--supervisor-pid", type=int, help=argparse.SUPPRESS)
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    if args.no_supervisor and args.heartbeat:
        # A loop process started by a supervisor as a new interpreter: the handshake covers
        # everything it does, planning included (an error there is its one line, exit 2).
        from tankctl.cli.main import report_errors
        from tankctl.runtime.heartbeat import mark_finished

        code = report_errors("run", lambda: _main(args))
        mark_finished(Path(args.heartbeat))
        return code
    return _main(args)


def _main(args: argparse.Namespace) -> int:
    from tankctl.cli.main import report_errors
    from tankctl.console.terminal import console_possible
    from tankctl.hal.sim.faults import parse_fault
    from tankctl.laws.user import is_user_law
    from tankctl.runtime.plan import plan_run

    plan = plan_run(
        **{flag.key: getattr(args, flag.key) for flag in RUN_FLAGS},
        faults=[parse_fault(f) for f in args.fault],
        # A loop its supervisor started as a new interpreter: the supervisor holds the
        # --sim-ao register's lock for the run (docs/hardening.md).
        claim_sim_ao=not (args.no_supervisor and args.supervisor_pid is not None),
    )
    # Checked here, so a bad path or address is one line before any child or rig starts
    # (a loop process started as a new interpreter checks them again).
    commands_path = None
    if args.commands:
        from tankctl.console.commandfile import prepare

        commands_path = prepare(args.commands)
    foxglove = None
    if args.foxglove is not None:
        from tankctl.console.foxglove import parse_address

        foxglove = parse_address(args.foxglove)

    def run_loop() -> int:
        from tankctl.cli.session import execute

        # The console runs in the loop process (a supervised child shares the terminal).
        console = not args.no_console and console_possible()
        return execute(plan, console=console, commands_path=commands_path, foxglove=foxglove)

    if args.no_supervisor:
        if args.heartbeat:
            plan.heartbeat_path = Path(args.heartbeat)
        if args.supervisor_pid is not None:
            watch_supervisor(plan, args.supervisor_pid)
        return run_loop()  # a supervised one marks its clean end in main
    from tankctl.config import DaqmxHardware
    from tankctl.runtime.supervisor import run_supervised

    supervisor_pid = os.getpid()
    hardware = isinstance(plan.rig.hardware, DaqmxHardware)
    if hardware:
        from tankctl.hal.daqmx.driver import load_driver

        load_driver()  # no driver: one line and exit 2 here, before any child starts

    def loop_in_fork(register: Path | None, heartbeat: Path) -> int:
        # The forked loop process: the plan made here, the supervisor's register and heartbeat.
        plan.sim_ao_path = register
        plan.heartbeat_path = heartbeat
        watch_supervisor(plan, supervisor_pid)
        return finished(plan, report_errors("run", run_loop))

    return run_supervised(
        args.argv,
        rig=plan.rig,
        log_path=plan.log_path,
        sim_ao=plan.sim_ao_path,
        period_s=plan.run.period_s,
        speed=plan.speed,
        # On the rig the loop gets a fresh interpreter: this process has loaded the NI
        # driver library, and NI does not say that a fork of it is safe to use.
        loop=None if hardware else loop_in_fork,
        law=plan.run.controller if is_user_law(plan.run.controller) else None,
    )


def finished(plan: RunPlan, code: int) -> int:
    """The loop process leaves through its own exit path (0 V written or the rig never
    opened, the log closed, the error said): tell the supervisor, then exit with ``code``.
    Any other way out (``os._exit``, a signal, an escaped exception) leaves no such mark,
    and the supervisor drives 0 V and finishes the log itself (docs/safety.md)."""
    from tankctl.runtime.heartbeat import mark_finished

    mark_finished(plan.heartbeat_path)
    return code


def watch_supervisor(plan: RunPlan, supervisor_pid: int) -> None:
    """In the loop process: stop at 0 V when the supervisor dies (SIGTERM from the kernel
    on Linux, and the loop's own check every few cycles everywhere)."""
    from tankctl.runtime.parentwatch import arm_death_signal

    arm_death_signal()
    plan.supervisor_pid = supervisor_pid  # a supervisor already gone is seen at cycle 0
