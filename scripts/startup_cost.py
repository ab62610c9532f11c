"""What starting the loop's helpers as interpreters costs (issue 23; docs/performance.md).

Two figures, each over ``--n`` runs (min / median ms):

- **first cycle**: ``tankctl run --setpoint 40 --duration 0 --no-console --log L``
  from the moment the command starts to the first sample's log time (the figure
  ``tankctl bench`` reports; the target is 400 ms), plain and with ``--foxglove 0``
  (which waits for the writer to serve before the first cycle);
- **writer start**: in this process, ``RingPublisher.spawn`` to the writer
  process running (its interpreter started, the log resumed, its first drain due):
  what the loop does not wait for; beside it what a fork of this process took to
  run its first line in the child (what the writer cost before, POSIX only).

``--tree DIR`` runs the first-cycle figure with another checkout of tankctl first on
``PYTHONPATH`` as well, interleaved (ABAB), to compare with the commit before.

    python scripts/startup_cost.py --n 10 [--tree /path/to/old/checkout]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def first_cycle_ms(tree: Path, log: Path, *extra: str) -> float:
    from tankctl.log.read import read_run

    env = {**os.environ, "PYTHONPATH": str(tree)}
    t0 = time.time_ns()
    subprocess.run(
        [sys.executable, "-m", "tankctl", "run", "--setpoint", "40", "--duration", "0",
         "--no-console", "--log", str(log), *extra],
        stdout=subprocess.DEVNULL, check=True, env=env, cwd=tempfile.gettempdir(),
    )  # fmt: skip
    return (int(read_run(log).log_times_ns[0]) - t0) / 1e6


def writer_start_ms(folder: Path) -> float:
    from tankctl.log.writer import RunLog
    from tankctl.log.writerprocess import RingPublisher

    pub = RingPublisher(
        RunLog(folder / f"w{time.monotonic_ns()}.mcap", library="startup_cost"),
        wall0_ns=time.time_ns(),
        period_ns=10_000_000,
        capacity=1024,
        start_writer=False,
    )
    t0 = time.perf_counter()
    pub.spawn()
    if not pub.wait_started(30.0):
        raise SystemExit("the writer did not start")
    took = (time.perf_counter() - t0) * 1e3
    pub.close()
    return took


def fork_start_ms() -> float:
    """A fork of this process (numpy and tankctl loaded) until the child's first line."""
    r, w = os.pipe()
    t0 = time.perf_counter()
    pid = os.fork()
    if pid == 0:
        os.write(w, b"x")
        os._exit(0)
    os.read(r, 1)
    took = (time.perf_counter() - t0) * 1e3
    os.waitpid(pid, 0)
    os.close(r)
    os.close(w)
    return took


def _line(name: str, values: list[float]) -> str:
    return f"{name:<34} min {min(values):7.1f}  median {statistics.median(values):7.1f} ms"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--tree", type=Path, help="another checkout to compare with (interleaved)")
    args = ap.parse_args()
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"host load average {load}, {os.cpu_count()} CPUs, Python {sys.version.split()[0]}")
    trees = {"this tree": ROOT}
    if args.tree is not None:
        trees[f"{args.tree}"] = args.tree.resolve()
    plain: dict[str, list[float]] = {name: [] for name in trees}
    fox: list[float] = []
    writer: list[float] = []
    forks: list[float] = []
    have_fox = True
    try:
        import foxglove  # noqa: F401
    except ImportError:
        have_fox = False
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for i in range(args.n):
            for j, (name, tree) in enumerate(trees.items()):
                plain[name].append(first_cycle_ms(tree, folder / f"p{i}-{j}.mcap"))
            if have_fox:
                fox.append(first_cycle_ms(ROOT, folder / f"f{i}.mcap", "--foxglove", "0"))
            writer.append(writer_start_ms(folder))
            if hasattr(os, "fork"):
                forks.append(fork_start_ms())
    for name, values in plain.items():
        print(_line(f"first cycle ({name})", values))
    if fox:
        print(_line("first cycle, --foxglove (this tree)", fox))
    print(_line("writer start (spawn → running)", writer))
    if forks:
        print(_line("a fork, to the child's first line", forks))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
