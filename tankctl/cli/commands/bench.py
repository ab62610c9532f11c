"""``tankctl bench``: the performance figures, against a bare baseline measured in the same run."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "bench",
        help="measure loop timing, lock-step speed, law cost and startup",
        description="Runs every figure of the timing targets and prints a table (also JSON). "
        "Timing is compared with a bare sleep loop measured in the same run; host steal "
        "time is recorded beside each phase. The full run takes ~26 minutes; --quick ~4.",
    )
    p.add_argument("--rt100", type=float, default=600.0, metavar="S", help="100 Hz run length (s)")
    p.add_argument(
        "--rt1k",
        type=float,
        default=60.0,
        metavar="S",
        help="1 kHz run length (s), once without the console and once with it",
    )
    p.add_argument("--quick", action="store_true", help="60 s at 100 Hz and 20 s at 1 kHz")
    p.add_argument(
        "--slices",
        type=_slices,
        default=5,
        metavar="N",
        help="alternate baseline and tankctl in N slices of each real-time figure, so both "
        "see the same host conditions (default 5)",
    )
    p.add_argument(
        "--out", type=Path, metavar="JSON", help="results file (default runs/bench-<UTC>.json)"
    )
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    from tankctl.cli.bench import run_cli

    return run_cli(args.rt100, args.rt1k, args.quick, args.out, args.slices)


def _slices(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return n
