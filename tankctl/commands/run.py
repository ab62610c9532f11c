"""``tankctl run``: the control loop."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from tankctl.names import LAWS


def register(sub: Any) -> None:
    from tankctl.faultkinds import HELP

    faults = "; ".join(f"{k}: {v}" for k, v in HELP.items())
    p = sub.add_parser(
        "run",
        help="run the control loop",
        description="Run the control loop on the virtual tank (default) or the rig. "
        "Every sample is logged to MCAP.",
        epilog="Exit codes: 0 done, 1 runtime fault, 2 usage or config error, 130 interrupted.",
    )
    p.add_argument(
        "--controller", choices=LAWS, help="control law (default from the run config: ntsmc)"
    )
    p.add_argument("--setpoint", type=float, metavar="PCT", help="level setpoint, percent")
    p.add_argument("--rig", metavar="NAME|PATH", help="rig file (default: sim, or $TANKCTL_RIG)")
    p.add_argument(
        "--gains", metavar="NAME|PATH", help="gain set (default: default; 'paper' = Table 1)"
    )
    p.add_argument("--config", metavar="PATH", help="run config (default: config/run.yaml)")
    p.add_argument("--profile", metavar="NAME|PATH", help="experiment profile, e.g. paper")
    p.add_argument("--duration", type=float, metavar="S", help="run length in seconds")
    p.add_argument("--period", type=float, metavar="S", help="sample period (default 0.1 s)")
    p.add_argument(
        "--speed",
        metavar="1|N|max",
        help="real time (1), N× real time, or lock-step (max); sim only",
    )
    p.add_argument("--log", metavar="PATH", help="MCAP log path (default runs/<UTC>-<law>.mcap)")
    p.add_argument(
        "--seed", type=int, metavar="N", help="sim noise seed (default from the rig file)"
    )
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="KIND@T[:D][=V]",
        help=f"inject a sim fault at T s for D s (repeatable). Kinds: {faults}",
    )
    p.add_argument(
        "--realtime",
        action="store_true",
        help="SCHED_FIFO, CPU pinning and gc off for the loop thread, where permitted",
    )
    p.add_argument(
        "--predictor",
        choices=("none", "smith"),
        help="dead-time compensation in front of the law (default none)",
    )
    p.add_argument(
        "--predictor-model",
        metavar="PATH",
        help="model file with a 'predictor:' section (gain, tau_s, dead_time_s); "
        "default: the rig file's, or the sim plant",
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
    p.add_argument(
        "--sim-ao",
        metavar="PATH",
        help="sim only: keep the virtual analog output in this register file, readable "
        "from other processes (default: a temporary file owned by the supervisor)",
    )
    # Internal: the supervisor's hung-loop watchdog file, for a loop it starts as a new
    # interpreter (a forked loop gets it directly).
    p.add_argument("--heartbeat", metavar="PATH", help=argparse.SUPPRESS)
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    from tankctl.console.terminal import console_possible
    from tankctl.hal.faults import parse_fault
    from tankctl.plan import plan_run

    plan = plan_run(
        config=args.config,
        controller=args.controller,
        setpoint_pct=args.setpoint,
        rig=args.rig,
        gains=args.gains,
        profile=args.profile,
        duration_s=args.duration,
        period_s=args.period,
        speed=args.speed,
        log=args.log,
        realtime=args.realtime,
        seed=args.seed,
        faults=[parse_fault(f) for f in args.fault],
        sim_ao=args.sim_ao,
        predictor=args.predictor,
        predictor_model=args.predictor_model,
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
        from tankctl.app import execute

        # The console runs in the loop process (a supervised child shares the terminal).
        console = not args.no_console and console_possible()
        return execute(plan, console=console, commands_path=commands_path, foxglove=foxglove)

    if args.no_supervisor:
        if args.heartbeat:
            plan.heartbeat_path = Path(args.heartbeat)
        return run_loop()
    from tankctl.config import DaqmxHardware
    from tankctl.supervisor import run_supervised

    hardware = isinstance(plan.rig.hardware, DaqmxHardware)
    if hardware:
        from tankctl.hal.daqmx_driver import load_driver

        load_driver()  # no driver: one line and exit 2 here, before any child starts

    def loop_in_fork(register: Path | None, heartbeat: Path) -> int:
        # The forked loop process: the plan made here, the supervisor's register and heartbeat.
        from tankctl.cli import report_errors

        plan.sim_ao_path = register
        plan.heartbeat_path = heartbeat
        return report_errors("run", run_loop)

    return run_supervised(
        args.argv,
        rig=plan.rig,
        log_path=plan.log_path,
        sim_ao=plan.sim_ao_path,
        period_s=plan.run.period_s,
        # On the rig the loop gets a fresh interpreter: this process has loaded the NI
        # driver library, and NI does not say that a fork of it is safe to use.
        loop=None if hardware else loop_in_fork,
    )
