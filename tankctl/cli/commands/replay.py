"""``tankctl replay``: a law open-loop over the recorded measurements of a log."""

from __future__ import annotations

import argparse
import math
from typing import Any

from tankctl.core.names import LAWS


def register(sub: Any) -> None:
    p = sub.add_parser(
        "replay",
        help="feed a log's measurements through a law open-loop and compare the outputs",
        description="Feed the recorded measurements, setpoints and mode changes of a log "
        "through the control code as it is now and compare its outputs with the recorded "
        "ones (max and RMS difference). With the log's own law and gains a match confirms "
        "that the log was produced by this code. Exit 0 if every difference is within "
        "--tolerance, 1 if not.",
    )
    p.add_argument("log", metavar="RUN.mcap", help="a run log")
    p.add_argument(
        "--controller",
        metavar="LAW",
        help=f"law to replay: {', '.join(LAWS)} or MODULE:CLASS "
        "(default: the law the log recorded on each cycle)",
    )
    p.add_argument(
        "--gains", metavar="NAME|PATH", help="gain set (default: the one recorded in the log)"
    )
    p.add_argument(
        "--tolerance",
        type=float,
        default=1e-9,
        metavar="V",
        help="largest difference that counts as a match (default 1e-9)",
    )
    p.add_argument("--json", action="store_true", help="print the comparison as JSON")
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    import json

    from tankctl.config import load_gains
    from tankctl.core.errors import UsageError
    from tankctl.log.read import exit_code, read_log
    from tankctl.runtime.replay import replay

    if not math.isfinite(args.tolerance) or args.tolerance < 0:
        raise UsageError(f"--tolerance: expected a finite number >= 0, got {args.tolerance:g}")
    gains = load_gains(args.gains)[0] if args.gains else None
    data = read_log(args.log, "replay")
    result = replay(data, controller=args.controller, gains=gains)
    diffs = (result.u_v, result.u_unclamped_v, result.s)
    match = result.compared > 0 and all(d.max_abs <= args.tolerance for d in diffs)
    if args.json:
        print(json.dumps({**result.to_dict(), "match": match, "tolerance": args.tolerance}))
        return exit_code(0 if match else 1, data)
    print(
        f"replay of {data.path.name}: law {result.controller}, gains {result.gains}; "
        f"{result.compared} of {result.cycles} cycles compared (the law ran in AUTO)"
    )
    for name, d in (("u (applied)", result.u_v), ("u before clamp", result.u_unclamped_v),
                    ("surface s", result.s)):  # fmt: skip
        at = "" if d.t_max_s is None or d.max_abs == 0 else f" at t = {d.t_max_s:g} s"
        print(f"  {name:<15} max |Δ| {d.max_abs:.3g}  rms {d.rms:.3g}{at}")
    for note in result.notes:
        print(f"  note: {note}")
    verdict = "MATCH" if match else "DIFFERS"
    print(f"{verdict}: tolerance {args.tolerance:g}")
    return exit_code(0 if match else 1, data)
