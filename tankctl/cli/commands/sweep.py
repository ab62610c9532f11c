"""``tankctl sweep``: grids of gains × plants × noise seeds → a JSON-lines metrics table."""

from __future__ import annotations

import argparse
from typing import Any

from tankctl.core.names import LAWS


def register(sub: Any) -> None:
    p = sub.add_parser(
        "sweep",
        help="grid of gains x plants x noise seeds on the batch simulator (JSON lines)",
        description="Simulate every point of a gain grid on every plant and noise seed with "
        "the batch simulator and write one JSON line of metrics per run. Runs on all "
        "local cores by default, or on an existing Dask distributed cluster.",
        epilog="Example: tankctl sweep --controller ntsmc --grid k=0.01:0.1:5 "
        "--grid omega=0.1,0.3,1 --plants eq29,eq31 --seeds 1,2 -o sweep.jsonl",
    )
    p.add_argument("--controller", choices=LAWS, required=True, help="law")
    p.add_argument(
        "--gains", default="tuned", metavar="NAME|PATH", help="base gain set (default tuned)"
    )
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=SPEC",
        help="a law parameter and its values: v1,v2,... or lo:hi:n (log) or lin:lo:hi:n; "
        "repeat for a product grid (none: the base set alone)",
    )
    p.add_argument("--plants", default="eq29,eq31", metavar="LIST", help="(default eq29,eq31)")
    p.add_argument("--seeds", default="1", metavar="LIST", help="noise seeds (default 1)")
    p.add_argument("--profile", default="paper", metavar="NAME|PATH", help="(default paper)")
    p.add_argument("--rig", default="sim", metavar="NAME|PATH", help="sim rig")
    p.add_argument("--period", type=float, default=0.1, metavar="S", help="sample period")
    p.add_argument("--chunk", type=int, default=128, metavar="N", help="gain sets per job")
    p.add_argument("--workers", type=int, metavar="N", help="local processes (default: all cores)")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on this Dask distributed scheduler (tcp://host:8786); needs tankctl[dask]",
    )
    p.add_argument("-o", "--output", metavar="PATH", help="JSON lines file (default stdout)")
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    import json
    import math
    import os
    import sys
    from pathlib import Path

    from tankctl.batch.plantset import parse_plants
    from tankctl.batch.sweep import chunks, grid_gain_sets, parse_grid
    from tankctl.cli.commands.tune import _ints
    from tankctl.config import SimHardware, load_gains, load_profile, load_rig
    from tankctl.core.errors import UsageError

    if args.chunk < 1:
        raise UsageError("--chunk: must be at least 1")
    if args.workers is not None and args.workers < 1:
        raise UsageError("--workers: must be at least 1")
    if not (math.isfinite(args.period) and args.period > 0):
        raise UsageError("--period: expected a positive number")
    base, _ = load_gains(args.gains)
    if getattr(base, args.controller) is None:
        raise UsageError(f"--gains {args.gains}: no {args.controller!r} section")
    points = grid_gain_sets(base, args.controller, parse_grid(args.grid))
    plants = parse_plants(args.plants)
    seeds = _ints(args.seeds, "--seeds")
    rig, _ = load_rig(args.rig)
    if not isinstance(rig.hardware, SimHardware):
        raise UsageError(f"--rig {args.rig}: sweeps need a sim rig")
    profile, _ = load_profile(args.profile)
    if not profile.setpoints or profile.duration_s is None:
        raise UsageError(f"--profile {args.profile}: needs setpoints and a duration")
    out_path = Path(args.output) if args.output else None
    if out_path is not None and out_path.exists():
        raise UsageError(f"-o {out_path}: file exists (refusing to overwrite)")
    jobs = list(
        chunks(args.controller, points, plants, seeds, rig, profile, args.period, args.chunk)
    )
    runs = len(points) * len(plants) * len(seeds)
    where = args.scheduler or f"{args.workers or os.cpu_count() or 1} local process(es)"
    print(
        f"sweep {args.controller}: {len(points)} gain sets x {len(plants)} plants x "
        f"{len(seeds)} seeds = {runs} runs in {len(jobs)} job(s) on {where}",
        file=sys.stderr,
    )
    out = out_path.open("x", encoding="utf-8") if out_path else sys.stdout
    try:
        for rows in _execute(jobs, args.scheduler, args.workers):
            for row in rows:
                out.write(json.dumps(row, allow_nan=False) + "\n")
    finally:
        if out_path:
            out.close()
    if out_path:
        print(f"wrote {runs} rows to {out_path}", file=sys.stderr)
    return 0


def _execute(jobs: list[Any], scheduler: str | None, workers: int | None) -> Any:
    """Rows of each job, in job order."""
    import os

    from tankctl.batch.sweep import run_chunk

    if scheduler:
        yield from _on_dask(jobs, scheduler)
        return
    n = workers or os.cpu_count() or 1
    if n == 1 or len(jobs) == 1:
        for job in jobs:
            yield run_chunk(job)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    ctx = multiprocessing.get_context("spawn")  # no forked copies of threads (rich, dask)
    with ProcessPoolExecutor(max_workers=min(n, len(jobs)), mp_context=ctx) as pool:
        yield from pool.map(run_chunk, jobs)


def _on_dask(jobs: list[Any], scheduler: str) -> Any:
    from tankctl.batch.sweep import run_chunk
    from tankctl.core.errors import UsageError

    try:
        from distributed import Client
    except ImportError:
        raise UsageError(
            "--scheduler: Dask distributed is not installed (pip install 'tankctl[dask]')"
        ) from None
    try:
        client = Client(scheduler, timeout="10s")  # type: ignore[no-untyped-call]
    except (OSError, TimeoutError) as exc:
        raise UsageError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    try:
        futures = client.map(run_chunk, jobs, pure=False)
        for future in futures:
            yield future.result()
    finally:
        client.close()  # type: ignore[no-untyped-call]
