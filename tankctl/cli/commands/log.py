"""``tankctl log``: work on run logs. ``tankctl log recover BROKEN.mcap -o FIXED.mcap``
finishes a log whose writer was killed."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from tankctl.core.errors import EXIT_USAGE


def register(sub: Any) -> None:
    p = sub.add_parser(
        "log",
        help="work on run logs (recover a killed log)",
        description="Work on MCAP run logs.",
    )
    actions = p.add_subparsers(dest="log_action", metavar="ACTION", parser_class=type(p))
    rec = actions.add_parser(
        "recover",
        help="finish a log whose writer was killed",
        description="Copy every complete chunk of a killed (unfinished) log into a new, "
        "finished and indexed MCAP file that any reader opens. The input is not changed.",
        epilog="Exit codes: 0 written, 1 written with damaged chunks skipped (or nothing "
        "recoverable), 2 bad arguments or not an MCAP file.",
    )
    rec.add_argument("broken", metavar="BROKEN.mcap", help="the unfinished log")
    rec.add_argument(
        "-o",
        "--output",
        metavar="FIXED.mcap",
        help="where to write the finished log (default: BROKEN.recovered.mcap; never overwritten)",
    )
    p.set_defaults(handler=main, log_parser=p)


def main(args: argparse.Namespace) -> int:
    if args.log_action != "recover":
        args.log_parser.print_help()
        return EXIT_USAGE
    from tankctl.log.recover import recover

    src = Path(args.broken)
    dst = Path(args.output) if args.output else src.with_name(f"{src.stem}.recovered.mcap")
    report = recover(src, dst)
    print(f"recovered {src} → {dst}: {report.describe()}")
    return 1 if report.damage.damaged else 0  # written, but damaged chunks were lost
