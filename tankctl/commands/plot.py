"""``tankctl plot``: the paper's panels of one or more run logs as a PNG."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "plot",
        help="the paper's panels (level, pump output, sliding surface, error) as a PNG",
        description="Level and setpoint, pump output, sliding surface and error of one or "
        "more runs, overlaid. Needs matplotlib: pip install 'tankctl[plot]'.",
    )
    p.add_argument("logs", nargs="+", metavar="RUN.mcap", help="run logs (overlaid)")
    p.add_argument("-o", "--output", metavar="PNG", help="output file (default: first log .png)")
    p.add_argument("--from", dest="t_from", type=float, metavar="S", help="start time, s")
    p.add_argument("--to", dest="t_to", type=float, metavar="S", help="end time, s")
    p.add_argument("--title", help="figure title")
    p.set_defaults(handler=main)


def _label(data: Any, others: list[Any]) -> str:
    run = data.run
    law = f"{run.get('controller', '?')} ({run.get('gains', '?')})"
    same = sum(1 for o in others if o.run.get("controller") == run.get("controller")
               and o.run.get("gains") == run.get("gains"))  # fmt: skip
    return law if same <= 1 else f"{data.path.stem}: {law}"


def main(args: argparse.Namespace) -> int:
    from tankctl.analysis.plot import figure_class, plot_runs
    from tankctl.errors import LogPathError, UsageError
    from tankctl.log.read import exit_code, read_log

    figure_class()  # one clear line before reading any log if matplotlib is missing
    for flag, value in (("--from", args.t_from), ("--to", args.t_to)):
        if value is not None and not math.isfinite(value):
            raise UsageError(f"{flag}: expected a finite number, got {value}")
    out = Path(args.output) if args.output else Path(args.logs[0]).with_suffix(".png")
    if out.suffix.lower() != ".png":
        raise UsageError(f"-o {out}: the output is a PNG file (name it .png)")
    if not out.parent.is_dir():
        raise LogPathError(f"-o {out}: directory {out.parent} does not exist")
    runs = [read_log(path, "plot") for path in args.logs]  # no samples: no PNG
    t_range = None
    if args.t_from is not None or args.t_to is not None:
        t_range = (args.t_from or 0.0, math.inf if args.t_to is None else args.t_to)
    plot_runs(
        [(_label(d, runs), d.samples) for d in runs],
        out,
        title=args.title or ", ".join(d.path.stem for d in runs),
        t_range_s=t_range,
    )
    print(f"wrote {out}")
    return exit_code(0, *runs)
