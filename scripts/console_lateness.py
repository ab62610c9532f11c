"""Loop lateness at 100 Hz with the operator console on and off (issue 4).

Runs ``tankctl run --period 0.01 --duration D`` inside a detached tmux pane
(120×40, so both runs have a real terminal): once with ``--no-console``
(status lines), once with the console, and once with the console but Python's
default 5 ms GIL switch interval (to show why the runtime lowers it to 0.1 ms). Before
them, a bare sleep-then-spin loop at the same period in a plain Python process
is the baseline the machine gives. Every figure comes with the host steal
from /proc/stat over the same interval, and the 1-minute load average at its
end (other work on the machine shows there, not in steal).

    .venv/bin/python scripts/console_lateness.py --duration 60

Reads every sample's ``lateness_us`` from the logs (exact percentiles over the
run, not the per-second /tank/stats windows) and the per-second stats' max.
Timing is noisy on a shared 2-vCPU VM: compare the rows of one invocation.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tankctl.log.read import read_run
from tankctl.runtime.clock import RealTimeClock

ROOT = Path(__file__).resolve().parent.parent
# The runtime lowers the GIL switch interval to 0.1 ms for real-time runs; this keeps
# Python's 5 ms default instead, to show what the lower value buys.
DEFAULT_SWITCH = "import sys; sys.setswitchinterval = lambda interval: None; "


def cpu_jiffies() -> tuple[int, int]:
    """(steal, total) jiffies summed over CPUs, from /proc/stat."""
    with open("/proc/stat") as f:
        fields = [int(x) for x in f.readline().split()[1:]]
    return fields[7] if len(fields) > 7 else 0, sum(fields[:8])


def steal_pct(before: tuple[int, int], after: tuple[int, int]) -> float:
    total = after[1] - before[1]
    return 100.0 * (after[0] - before[0]) / total if total else float("nan")


def bare_loop(period_s: float, duration_s: float) -> np.ndarray:
    clock = RealTimeClock()
    period_ns = round(period_s * 1e9)
    n = round(duration_s / period_s)
    late = np.empty(n)
    start = clock.now_ns()
    for k in range(n):
        deadline = start + (k + 1) * period_ns
        clock.sleep_until(deadline)
        late[k] = (clock.now_ns() - deadline) / 1e3
    return late


def gil_worst_case(period_s: float, duration_s: float, switch_s: float | None) -> np.ndarray:
    """Lateness of a sleep+spin loop on the main thread while a thread of the same
    process renders console frames back to back (switch_s None: no render thread).

    Worst case: 100 % render duty instead of the console's ~1 %, real frames of a
    real run's state (a 300 s lock-step run), drawn to a 120 × 40 in-memory terminal.
    """
    import io
    import threading

    from rich.console import Console

    from tankctl.console.live import ConsoleDriver
    from tankctl.console.snapshot import observe, static_from
    from tankctl.runtime.assembly import build_runtime
    from tankctl.runtime.clock import VirtualClock
    from tankctl.runtime.lockstep import sim_plan

    if switch_s is None:
        return bare_loop(period_s, duration_s)
    plan = sim_plan(setpoint_pct=40.0, duration_s=300.0)
    runtime, _ = build_runtime(plan, clock=VirtualClock())
    runtime.run()
    out = io.StringIO()
    con = Console(file=out, width=120, height=40, force_terminal=True, color_system="truecolor")
    static = static_from(runtime, plan.gains.name, "runs/x.mcap", 1.0)
    driver = ConsoleDriver(runtime, static, console=con, keys=False)
    for t_s in range(0, 300):
        driver.trend.add(float(t_s), (40.0 + (t_s % 7) * 0.1, 40.0, 2.0 + (t_s % 3)))
    observe(driver.trend, runtime)
    driver.live.start()
    stop = threading.Event()

    def render() -> None:
        while not stop.is_set():
            driver.render_once()
            out.seek(0)
            out.truncate()

    old = sys.getswitchinterval()
    sys.setswitchinterval(switch_s)
    thread = threading.Thread(target=render, daemon=True)
    thread.start()
    try:
        late = bare_loop(period_s, duration_s)
    finally:
        stop.set()
        thread.join()
        sys.setswitchinterval(old)
        driver.live.stop()
    frame_ms = driver.render_cpu_s / max(driver.frames, 1) * 1e3
    print(f"  {driver.frames} frames, {frame_ms:.2f} ms CPU per frame", file=sys.stderr)
    return late


def run_in_tmux(args: list[str], log: Path, prelude: str = "") -> int:
    sock = str(log.with_suffix(".sock"))  # a private tmux server in the temporary directory
    code = f"{prelude}from tankctl.cli.main import main; raise SystemExit(main())"
    cmd = " ".join([sys.executable, "-c", repr(code), *args, "--log", str(log)])
    shell = f"cd {ROOT} && {cmd}; echo bench-exit=$?; read _"
    tmux = ["tmux", "-S", sock, "-f", "/dev/null"]
    subprocess.run([*tmux, "new-session", "-d", "-x", "120", "-y", "40", "-s", "b", shell])
    try:
        while True:
            out = subprocess.run(
                [*tmux, "capture-pane", "-p", "-t", "b"], capture_output=True, text=True
            ).stdout
            if "bench-exit=" in out:
                return int(out.split("bench-exit=", 1)[1].split()[0])
            time.sleep(0.5)
    finally:
        subprocess.run([*tmux, "kill-server"], capture_output=True)


def row(name: str, late_us: np.ndarray, steal: float, misses: int, exits: str, load: float) -> str:
    p50, p99, p999 = np.percentile(late_us, [50, 99, 99.9])
    return (
        f"| {name} | {len(late_us)} | {p50:.0f} | {p99:.0f} | {p999:.0f} | {late_us.max():.0f} "
        f"| {misses} | {exits} | {steal:.2f} | {load:.1f} |"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="seconds per run")
    ap.add_argument("--period", type=float, default=0.01)
    ap.add_argument(
        "--repeat", type=int, default=1, help="runs per configuration, interleaved, pooled"
    )
    ap.add_argument(
        "--gil-duration", type=float, default=20.0, help="seconds per in-process worst case"
    )
    ap.add_argument("--skip-tmux", action="store_true", help="only the in-process worst case")
    opts = ap.parse_args()
    if shutil.which("tmux") is None:
        print("needs tmux", file=sys.stderr)
        return 2
    base = ["run", "--period", str(opts.period), "--duration", str(opts.duration)]
    # The loop in the process started here (not a supervised child), so the prelude
    # reaches it; lateness is the loop's either way.
    base += ["--setpoint", "40", "--no-supervisor"]
    configs = [
        ("console off (--no-console)", [*base, "--no-console"], ""),
        ("console on", base, ""),
        ("console on, GIL switch interval left at 5 ms", base, DEFAULT_SWITCH),
    ]
    pooled: dict[str, dict[str, list[float]]] = {
        name: {"late": [], "misses": [], "exit": [], "steal_j": [], "total_j": [], "load": []}
        for name in ["bare", *(c[0] for c in configs)]
    }

    def account(name: str, j0: tuple[int, int], j1: tuple[int, int]) -> None:
        acc = pooled[name]
        acc["steal_j"].append(j1[0] - j0[0])
        acc["total_j"].append(j1[1] - j0[1])
        acc["load"].append(os.getloadavg()[0])

    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(0 if opts.skip_tmux else opts.repeat):
            j0 = cpu_jiffies()
            pooled["bare"]["late"].extend(bare_loop(opts.period, opts.duration))
            account("bare", j0, cpu_jiffies())
            for i, (name, args, prelude) in enumerate(configs):
                log = Path(tmp) / f"run{rep}-{i}.mcap"
                j0 = cpu_jiffies()
                code = run_in_tmux(args, log, prelude)
                account(name, j0, cpu_jiffies())
                data = read_run(log)
                k = data.samples["k"]
                acc = pooled[name]
                acc["late"].extend(data.samples["lateness_us"])
                acc["misses"].append(int(k[-1] - k[0] + 1 - len(k)))
                acc["exit"].append(code)
            print(f"repeat {rep + 1}/{opts.repeat} done", file=sys.stderr, flush=True)

    if not opts.skip_tmux:
        print(
            f"period {opts.period} s, {opts.repeat} × {opts.duration:g} s per configuration "
            "(interleaved), lateness in µs"
        )
        print()
        columns = "run, samples, p50, p99, p99.9, max, missed, exit codes, steal %, load (1 min)"
        print("| " + " | ".join(columns.split(", ")) + " |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for name, acc in pooled.items():
            steal = 100.0 * sum(acc["steal_j"]) / max(sum(acc["total_j"]), 1)
            label = "bare sleep+spin loop (baseline)" if name == "bare" else name
            exits = ",".join(str(int(c)) for c in acc["exit"]) or "—"
            load = float(np.mean(acc["load"]))
            misses = int(sum(acc["misses"]))
            if acc["late"]:
                print(row(label, np.array(acc["late"]), steal, misses, exits, load))

    print()
    print(
        f"In-process worst case: {opts.gil_duration:g} s of a sleep+spin loop at {opts.period} s "
        "while a thread renders console frames back to back"
    )
    print()
    print("| render thread | samples | p50 | p99 | p99.9 | max | steal % | load (1 min) |")
    print("|---|---|---|---|---|---|---|---|")
    for label, switch in (
        ("none", None),
        ("GIL switch interval 5 ms (Python default)", 5e-3),
        ("GIL switch interval 0.1 ms (what the runtime sets)", 1e-4),
    ):
        j0 = cpu_jiffies()
        late = gil_worst_case(opts.period, opts.gil_duration, switch)
        steal = steal_pct(j0, cpu_jiffies())
        p50, p99, p999 = np.percentile(late, [50, 99, 99.9])
        print(
            f"| {label} | {len(late)} | {p50:.0f} | {p99:.0f} | {p999:.0f} | {late.max():.0f} "
            f"| {steal:.2f} | {os.getloadavg()[0]:.1f} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
