"""``tankctl plot``: the paper's per-law figure of one or more run logs (PNG, SVG, PDF)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "plot",
        help="the paper's panels (level, pump output, sliding surface, error) as PNG/SVG/PDF",
        description="Level and setpoint, pump output, sliding surface and error of a run, "
        "with a steady-state zoom; setpoint steps and disturbances marked; titled from the "
        "log (law, gains, plant, date). Several logs are overlaid. Needs matplotlib: "
        "pip install 'tankctl[plot]'.",
    )
    p.add_argument("logs", nargs="+", metavar="RUN.mcap", help="run logs (overlaid)")
    p.add_argument(
        "-o",
        "--output",
        metavar="FILE",
        help="output .png, .svg or .pdf (default: the first log's name with .png)",
    )
    p.add_argument("--from", dest="t_from", type=float, metavar="S", help="start time, s")
    p.add_argument("--to", dest="t_to", type=float, metavar="S", help="end time, s")
    p.add_argument("--title", help="figure title (default: from the logs' metadata)")
    p.add_argument(
        "--components",
        action="store_true",
        help="also draw the first log's law terms (feedforward, equivalent control, "
        "switching term, reference output; PID: P, I, D)",
    )
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    from tankctl.analysis.figure import from_log
    from tankctl.analysis.plot import check_output, figure_class, plot_runs
    from tankctl.core.errors import LogPathError, UsageError
    from tankctl.log.read import exit_code, read_log

    figure_class()  # one clear line before reading any log if matplotlib is missing
    for flag, value in (("--from", args.t_from), ("--to", args.t_to)):
        if value is not None and not math.isfinite(value):
            raise UsageError(f"{flag}: expected a finite number, got {value}")
    out = Path(args.output) if args.output else Path(args.logs[0]).with_suffix(".png")
    check_output(out)
    if not out.parent.is_dir():
        raise LogPathError(f"-o {out}: directory {out.parent} does not exist")
    runs = [read_log(path, "plot") for path in args.logs]  # no samples: no PNG
    t_range = None
    if args.t_from is not None or args.t_to is not None:
        t_range = (args.t_from or 0.0, math.inf if args.t_to is None else args.t_to)
    plot_runs(
        [from_log(d) for d in runs],
        out,
        title=args.title or "",
        t_range_s=t_range,
        components=args.components,
    )
    print(f"wrote {out}")
    return exit_code(0, *runs)
