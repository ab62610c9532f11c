"""What storing one sample costs the loop: ``RingPublisher.sample`` (the shared-memory
ring of a real-time run) against ``Publisher.sample`` (the in-process deque lock-step
runs and the API use), on a sample tuple like the loop's.

Two figures, because they differ by an order of magnitude on the loop's thread:

- hot: ``timeit`` best of 5, CPU time per call (``time.process_time``), the call
  repeated back to back, caches warm;
- after a sleep: one call after each ``--period`` sleep, as in the loop, wall time
  per call (``perf_counter_ns``) p50 / p99 over ``--calls`` calls; after the sleep
  the code and data the call touches are cold.

The writer process is started as in a run (``python -m tankctl.log.writerbody``; it
drains the ring); nothing is written to disk beyond a temporary log.

    .venv/bin/python scripts/push_cost.py --calls 300 --period 0.01
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
import timeit
from pathlib import Path
from typing import Any

from tankctl.log.schema import SAMPLE_FIELDS
from tankctl.log.writer import Publisher, RunLog
from tankctl.log.writerprocess import RingPublisher

PERIOD_NS = 10_000_000


def loop_like_sample(k: int) -> tuple[Any, ...]:
    row: dict[str, Any] = dict.fromkeys(SAMPLE_FIELDS, 1.25)
    row.update(t_s=k * 0.01, k=k, mode="AUTO", controller="ntsmc", status="OK")
    return tuple(row[name] for name in SAMPLE_FIELDS)


def hot_us(sample: Any, item: tuple[Any, ...]) -> float:
    timer = timeit.Timer(lambda: sample(item), timer=time.process_time)
    n = 20_000
    return min(timer.repeat(repeat=5, number=n)) / n * 1e6


def after_sleep_us(sample: Any, calls: int, period_s: float) -> tuple[float, float]:
    perf = time.perf_counter_ns
    costs = []
    for k in range(calls):
        item = loop_like_sample(k)
        time.sleep(period_s)
        t0 = perf()
        sample(item)
        costs.append((perf() - t0) / 1000.0)
    costs.sort()
    return statistics.median(costs), costs[min(len(costs) - 1, int(0.99 * len(costs)))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=300)
    ap.add_argument("--period", type=float, default=0.01, help="sleep between calls, s")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        ring = RingPublisher(
            RunLog(folder / "ring.mcap", library="push_cost"),
            wall0_ns=time.time_ns(),
            period_ns=PERIOD_NS,
            capacity=1 << 20,  # holds every call: nothing is dropped while timing
        )
        deque_pub = Publisher(
            RunLog(folder / "deque.mcap", library="push_cost"),
            wall0_ns=time.time_ns(),
            period_ns=PERIOD_NS,
            capacity=1 << 20,
            threaded=True,  # as in a real-time run; its thread is not started while timing
        )
        item = loop_like_sample(1)
        try:
            rows = []
            pubs = (("ring (RingPublisher.sample)", ring), ("deque (Publisher.sample)", deque_pub))
            for name, pub in pubs:
                hot = hot_us(pub.sample, item)
                p50, p99 = after_sleep_us(pub.sample, args.calls, args.period)
                rows.append((name, hot, p50, p99))
        finally:
            ring.close()
            deque_pub.close()
    print(f"store one sample, {args.calls} calls after a {args.period * 1e3:g} ms sleep")
    print(f"{'':30} {'hot CPU µs':>11} {'after sleep p50 µs':>19} {'p99 µs':>8}")
    for name, hot, p50, p99 in rows:
        print(f"{name:30} {hot:11.2f} {p50:19.1f} {p99:8.1f}")


if __name__ == "__main__":
    main()
