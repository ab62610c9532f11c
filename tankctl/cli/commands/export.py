"""``tankctl export RUN.mcap --csv|--parquet``: a log's samples as a table file."""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "export",
        help="write a log's samples as CSV or Parquet",
        description="Write every sample of a run log as one row (t_s, level_pct, u_v, ...) "
        "to RUN.csv or RUN.parquet beside it, or -o PATH (-o -: standard output). The file "
        "appears only once complete (written to a temporary file, then renamed). Parquet "
        "needs pandas and pyarrow.",
        epilog="Exit codes: 0 written, 1 unreadable log or output not written (nothing is left), "
        "2 bad arguments or missing package.",
    )
    p.add_argument("log", metavar="RUN.mcap", help="a run log")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--csv", dest="fmt", action="store_const", const="csv", help="CSV (default)")
    fmt.add_argument("--parquet", dest="fmt", action="store_const", const="parquet", help="Parquet")
    p.add_argument(
        "-o",
        "--output",
        metavar="PATH",
        help="output file (never overwritten); - for standard output",
    )
    p.set_defaults(handler=main, fmt="csv")


def main(args: argparse.Namespace) -> int:
    import sys
    from pathlib import Path

    from tankctl.api.export import export_run

    out = Path(args.output) if args.output else Path(args.log).with_suffix(f".{args.fmt}")
    if args.output == "-":
        rows = export_run(args.log, "-", args.fmt)
        print(f"wrote {rows} samples to standard output", file=sys.stderr)
        return 0
    rows = export_run(args.log, out, args.fmt)
    print(f"wrote {rows} samples to {out}")
    return 0
