"""The loop's ring store (``Rings.push``) of this tree against the one of another commit,
interleaved in one process, so both see the same host: hot CPU time per push
(``timeit``, ``time.process_time``, 15 × 20 000 pushes each, alternating) and wall time
of one push after each 10 ms sleep, as in the loop (600 each, alternating).

    .venv/bin/python scripts/push_layouts.py --old bb4d04f

(bb4d04f: the record with 24-byte text fields and a method push; this tree: numbers
only, text as codes, a generated push closure.) Needs git and a clone of the repository.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path
from typing import Any

from tankctl.log import ring as this_ring
from tankctl.log.schema import SAMPLE_FIELDS


def ring_module_at(commit: str, folder: Path) -> Any:
    repo = Path(__file__).resolve().parent.parent
    source = subprocess.run(
        ["git", "-C", str(repo), "show", f"{commit}:tankctl/log/ring.py"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    path = folder / "ring_at_commit.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("ring_at_commit", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["ring_at_commit"] = module
    spec.loader.exec_module(module)
    return module


def loop_like_sample() -> tuple[Any, ...]:
    row: dict[str, Any] = dict.fromkeys(SAMPLE_FIELDS, 1.25)
    row.update(k=3, mode="AUTO", controller="ntsmc", status="OK")
    return tuple(row[name] for name in SAMPLE_FIELDS)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old", required=True, help="the commit to compare with")
    args = ap.parse_args()
    item = loop_like_sample()
    with tempfile.TemporaryDirectory() as tmp:
        old = ring_module_at(args.old, Path(tmp))
        rings = {
            args.old: old.Rings.anonymous(1 << 16, 16),
            "this tree": this_ring.Rings.anonymous(1 << 16, 16),
        }

        def store(r: Any) -> None:
            if not r.push(item):  # full: the consumer's count jumps, as after a drain
                r.set("sample_r", r.get("sample_w"))

        hot: dict[str, list[float]] = {name: [] for name in rings}
        for _ in range(15):
            for name, r in rings.items():
                timer = timeit.Timer(lambda r=r: store(r), timer=time.process_time)
                hot[name].append(timer.timeit(20_000) / 20_000 * 1e9)
        cold: dict[str, list[float]] = {name: [] for name in rings}
        perf = time.perf_counter_ns
        for _ in range(600):
            for name, r in rings.items():
                time.sleep(0.01)
                t0 = perf()
                store(r)
                cold[name].append((perf() - t0) / 1000.0)
    print(f"{'':12} {'hot CPU ns min / median':>24} {'after a 10 ms sleep µs p50 / p99':>34}")
    for name in rings:
        h, c = sorted(hot[name]), sorted(cold[name])
        p99 = c[int(0.99 * len(c))]
        print(
            f"{name:12} {h[0]:11.0f} / {statistics.median(h):<10.0f}"
            f" {statistics.median(c):18.1f} / {p99:.1f}"
        )


if __name__ == "__main__":
    main()
