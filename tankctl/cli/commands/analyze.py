"""``tankctl analyze``: the metrics of one run log (docs/experiments.md)."""

from __future__ import annotations

import argparse
from typing import Any

from tankctl.cli.commands._analysis_args import add_metric_flags, disturbances_from, options_from


def register(sub: Any) -> None:
    p = sub.add_parser(
        "analyze",
        help="step metrics, error indices, chattering and loop timing of a run log",
        description="Per setpoint step: rise time (10→90 % of the step), settling time "
        "(into ±2 % of the step size), overshoot, all measured from the level at the step; "
        "disturbance peak deviation; IAE, ISE, MSE (volts, seconds) against the operator's "
        "target, and IAE against the setpoint path the law sees (a profile's ramp or "
        "filter) as a second figure; chattering of u; "
        "loop timing. A table for people, --json for scripts.",
    )
    p.add_argument("log", metavar="RUN.mcap", help="a run log")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    add_metric_flags(p)
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    from tankctl.analysis.render import print_metrics
    from tankctl.analysis.steps import analyze_run, to_json
    from tankctl.core.errors import TankctlError
    from tankctl.log.read import exit_code, read_log

    options = options_from(args)
    disturbances = disturbances_from(args)
    data = read_log(args.log, "analyze")
    try:
        metrics = analyze_run(data, options, disturbances=disturbances)
    except ValueError as exc:
        raise TankctlError(f"{args.log}: {exc}") from None
    if args.json:
        print(to_json([metrics]))
    else:
        print_metrics(metrics)
    return exit_code(0, data)
