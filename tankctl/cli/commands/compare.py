"""``tankctl compare``: the metrics of several run logs side by side."""

from __future__ import annotations

import argparse
from typing import Any

from tankctl.cli.commands._analysis_args import add_metric_flags, disturbances_from, options_from


def register(sub: Any) -> None:
    p = sub.add_parser(
        "compare",
        help="metrics of several run logs side by side",
        description="The metrics of tankctl analyze for several runs, one column per run.",
    )
    p.add_argument("logs", nargs="+", metavar="RUN.mcap", help="run logs")
    p.add_argument("--json", action="store_true", help="print a JSON list of the metrics")
    add_metric_flags(p)
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    from tankctl.analysis.render import print_comparison
    from tankctl.analysis.steps import analyze_run, to_json
    from tankctl.core.errors import TankctlError
    from tankctl.log.read import exit_code, read_log

    options = options_from(args)
    disturbances = disturbances_from(args)
    metrics = []
    runs = []
    for path in args.logs:
        data = read_log(path, "compare")
        runs.append(data)
        try:
            metrics.append(analyze_run(data, options, disturbances=disturbances))
        except ValueError as exc:
            raise TankctlError(f"{path}: {exc}") from None
    if args.json:
        print(to_json(metrics, single=False))
    else:
        print_comparison(metrics)
    return exit_code(0, *runs)
