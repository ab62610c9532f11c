"""How much of the log a SIGKILL of the loop process loses, and how fast the supervisor
drives 0 V. Real-time runs of ``tankctl run`` (supervised), each killed at a random
moment; the loss is measured from the sim's output register (every loop write is
counted there) against the samples the standard non-seeking mcap reader returns.

    .venv/bin/python scripts/crash_loss.py --kills 10 --period 0.1
    .venv/bin/python scripts/crash_loss.py --kills 5 --period 0.01

Host steal (from /proc/stat) is printed beside the figures: timing on a shared VM.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import statistics
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader

from tankctl.hal.sim.register import read_register


def steal_jiffies() -> int:
    with open("/proc/stat") as f:
        return int(f.readline().split()[8])


def one_kill(period_s: float, run_s: float, folder: Path) -> dict[str, float]:
    log, reg = folder / "run.mcap", folder / "ao.reg"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "tankctl",
            "run",
            "--period",
            str(period_s),
            "--setpoint",
            "40",
            "--no-console",
            "--log",
            str(log),
            "--sim-ao",
            str(reg),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    assert proc.stdout is not None
    proc.stdout.readline()
    proc.stdout.readline()  # the loop runs
    time.sleep(run_s)  # a random moment, not a chunk boundary
    loop = read_register(reg)
    wall_kill = time.time_ns()
    kill = time.monotonic_ns()
    os.kill(loop.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    after = read_register(reg)
    samples = []
    with open(log.with_name(log.name + ".broken"), "rb") as f:
        try:
            for _, ch, m in NonSeekingReader(f).iter_messages(log_time_order=False):
                if ch.topic == "/tank/sample":
                    samples.append((m.log_time, json.loads(m.data)["t_s"]))
        except (EndOfFile, struct.error):
            pass
    produced = after.writes - 2  # minus the 0 V at open and the supervisor's store
    lost = produced - len(samples)
    return {
        "lost_samples": lost,
        "lost_s": lost * period_s,
        # age of the newest sample on disk at the kill: the loss plus the period in progress
        "newest_age_s": (wall_kill - samples[0][0]) / 1e9 - samples[-1][1],
        "zero_after_kill_ms": (after.t_ns - kill) / 1e6,
        "returncode": proc.returncode,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=10)
    ap.add_argument("--period", type=float, default=0.1)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    rows = []
    steal0, t0 = steal_jiffies(), time.monotonic()
    for _ in range(args.kills):
        with tempfile.TemporaryDirectory() as d:
            rows.append(one_kill(args.period, rng.uniform(1.0, 4.0), Path(d)))
    steal_pct = (steal_jiffies() - steal0) / os.sysconf("SC_CLK_TCK") / (time.monotonic() - t0)
    for key in ("lost_samples", "lost_s", "newest_age_s", "zero_after_kill_ms"):
        values = [r[key] for r in rows]
        print(
            f"{key:20s} min {min(values):8.3f}  median {statistics.median(values):8.3f}"
            f"  max {max(values):8.3f}"
        )
    print(
        f"exit codes {sorted({r['returncode'] for r in rows})}; {args.kills} kills at period "
        f"{args.period:g} s; host steal {100 * steal_pct:.1f} % of one CPU during the runs"
    )


if __name__ == "__main__":
    main()
