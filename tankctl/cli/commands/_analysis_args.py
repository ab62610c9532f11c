"""Flags shared by the commands that compute run metrics (analyze, compare)."""

from __future__ import annotations

import argparse
import math
from typing import Any

from tankctl.core.errors import UsageError


def add_metric_flags(p: Any) -> None:
    p.add_argument(
        "--band", type=float, default=2.0, metavar="PCT", help="settling band, ±%% of the step size"
    )
    p.add_argument(
        "--hold",
        type=float,
        default=30.0,
        metavar="S",
        help="a step is settled only if it stays in the band this long before its window ends",
    )
    p.add_argument(
        "--smooth",
        type=float,
        default=1.0,
        metavar="S",
        help="moving average of the level for step metrics (0: raw samples)",
    )
    p.add_argument(
        "--window",
        type=float,
        default=100.0,
        metavar="S",
        help="steady window for the chattering amplitude (the end of the first step's window)",
    )
    p.add_argument(
        "--disturbance",
        action="append",
        default=None,
        metavar="T[:D]",
        help="a disturbance at T s lasting D s (default: from the log's config)",
    )


def options_from(args: argparse.Namespace) -> Any:
    from tankctl.analysis.steps import Options

    for flag, value, zero_ok in (
        ("--band", args.band, False),
        ("--hold", args.hold, True),
        ("--smooth", args.smooth, True),
        ("--window", args.window, False),
    ):
        if not math.isfinite(value) or value < 0 or (value == 0 and not zero_ok):
            bound = ">= 0" if zero_ok else "> 0"
            raise UsageError(f"{flag}: expected a finite number {bound}, got {value:g}")
    return Options(
        band_frac=args.band / 100.0,
        hold_s=args.hold,
        smooth_s=args.smooth,
        steady_window_s=args.window,
    )


def disturbances_from(args: argparse.Namespace) -> list[tuple[float, float]] | None:
    if args.disturbance is None:
        return None
    out = []
    for text in args.disturbance:
        start, _, length = text.partition(":")
        try:
            t_s = float(start)
            d_s = float(length) if length else 0.0
        except ValueError:
            raise UsageError(f"--disturbance {text!r}: expected T[:D] in seconds") from None
        if not (math.isfinite(t_s) and math.isfinite(d_s)) or t_s < 0 or d_s < 0:
            raise UsageError(f"--disturbance {text!r}: times must be finite and >= 0")
        out.append((t_s, d_s))
    return sorted(out)
