"""Lock-step with the log written inline (what tankctl does) against the same run with
the log written by the writer process (``log.writerprocess``), wall time of the paper
protocol (1000 s). The writer-process variant uses a ring that holds the whole run, so
nothing is dropped; it is the faster of the two only if encoding overlaps the loop.

    .venv/bin/python scripts/lockstep_writer.py --period 0.01 --repeats 3
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from tankctl.core.units import s_to_ns
from tankctl.log.writerprocess import RingPublisher
from tankctl.runtime.assembly import build_runtime
from tankctl.runtime.clock import VirtualClock
from tankctl.runtime.lockstep import sim_plan


def one(period_s: float, folder: Path, i: int, *, process: bool) -> float:
    plan = sim_plan(profile="paper", period_s=period_s)
    plan.log_path = folder / f"ls{i}-{process}.mcap"
    runtime, log = build_runtime(plan, clock=VirtualClock())
    if process:
        assert log is not None
        n = round(1000.0 / period_s) + 16
        runtime.publisher = RingPublisher(
            log, wall0_ns=time.time_ns(), period_ns=s_to_ns(period_s), capacity=n
        )
    t0 = time.perf_counter()
    result = runtime.run()
    wall = time.perf_counter() - t0
    assert result.exit_code == 0 and result.dropped == 0, result
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--period", type=float, default=0.01)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    best = {False: float("inf"), True: float("inf")}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeats):
            for process in (False, True) if i % 2 == 0 else (True, False):
                best[process] = min(best[process], one(args.period, Path(tmp), i, process=process))
    print(
        f"lock-step paper protocol at {1 / args.period:g} Hz, best of {args.repeats}: "
        f"inline {best[False]:.3f} s, writer process {best[True]:.3f} s"
    )


if __name__ == "__main__":
    main()
