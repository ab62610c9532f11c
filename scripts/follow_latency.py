"""How long after its deadline a sample reaches ``tankctl.follow``: a real-time
``tankctl run`` (speed 1, supervised, its own process) followed from this one; for
each sample, the wall time its batch arrived minus the sample's ``log_time`` (its
deadline on the wall clock). Printed, never asserted (timing on a shared machine).

    .venv/bin/python scripts/follow_latency.py --duration 20
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import tankctl


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="run length, s")
    parser.add_argument("--period", type=float, default=0.1, help="sample period, s")
    parser.add_argument("--poll", type=float, default=0.2, help="follow's poll_s")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "run.mcap"
        cmd = [sys.executable, "-m", "tankctl", "run", "--speed", "1", "--setpoint", "40"]
        cmd += ["--duration", str(args.duration), "--period", str(args.period)]
        proc = subprocess.Popen(
            [*cmd, "--no-console", "--log", str(log)], stdout=subprocess.DEVNULL
        )
        lags: list[np.ndarray] = []
        batches = 0
        follow = tankctl.follow(log, timeout_s=args.duration + 60, poll_s=args.poll)
        for batch in follow:
            now_ns = time.time_ns()
            if len(batch):
                batches += 1
                lags.append((now_ns - batch.log_times_ns) / 1e9)
        proc.wait()
    lag = np.concatenate(lags) if lags else np.zeros(0)
    print(f"follow: {follow.end}")
    print(f"{len(lag)} samples in {batches} batches (poll {args.poll:g} s)")
    if len(lag):
        p50, p99 = np.percentile(lag, [50, 99])
        print(f"deadline → in a batch: p50 {p50:.2f} s, p99 {p99:.2f} s, max {lag.max():.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
