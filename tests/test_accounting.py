"""Honest accounting (issue 25, D11, D12): missed deadlines, dropped samples (a full log
queue) and samples lost with a dead writer are three separate counts, in the log's
stats and events, in ``tankctl analyze`` and in the run's summary. Gaps in k are not
missed deadlines: a dropped sample leaves one too."""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
from mcap_check import read_validated

from tankctl.analysis.steps import analyze_run, loss_counts
from tankctl.log.read import read_run
from tankctl.log.schema import SAMPLE_FIELDS
from tankctl.log.writer import Publisher, RunLog
from tankctl.log.writerprocess import RingPublisher

PERIOD_NS = 10_000_000


def sample(k: int) -> tuple[Any, ...]:
    row: dict[str, Any] = dict.fromkeys(SAMPLE_FIELDS, 1.0)
    row.update(t_s=k * 0.01, k=k, mode="AUTO", controller="smc", status="OK")
    row.update(level_pct=40.0 + (k % 7) * 0.1, setpoint_pct=40.0, e_v=0.0)
    return tuple(row[name] for name in SAMPLE_FIELDS)


def feed(pub: Any, stall: Any) -> None:
    """10 cycles, 2 missed deadlines (the loop's overrun event), 38 cycles with the writer
    stalled (a 16-slot queue: 22 dropped), then 10 more once it drains again."""
    for k in range(10):
        pub.sample(sample(k))
    pub.event(0.1, "overrun", "2 deadline(s) missed", {"missed": 2, "k": 12})
    with stall():
        for k in range(12, 50):
            pub.sample(sample(k))
    for k in range(50, 60):
        pub.sample(sample(k))


@pytest.mark.skipif(not hasattr(os, "fork"), reason="the writer process needs fork")
def test_a_full_ring_counts_drops_not_misses(tmp_path: Path) -> None:
    import contextlib

    path = tmp_path / "run.mcap"
    pub = RingPublisher(
        RunLog(path, library="test"), wall0_ns=10**9, period_ns=PERIOD_NS, capacity=16,
        interval_s=0.005,
    )  # fmt: skip

    def drained() -> None:  # the writer took everything stored so far
        deadline = time.monotonic() + 30.0
        while pub.rings.depth() and time.monotonic() < deadline:
            time.sleep(0.002)
        assert pub.rings.depth() == 0

    @contextlib.contextmanager
    def stall() -> Any:
        drained()
        os.kill(pub.pid, signal.SIGSTOP)
        try:
            yield
        finally:
            os.kill(pub.pid, signal.SIGCONT)
        drained()

    feed(pub, stall)
    assert pub.dropped == 22  # 16 slots, with the writer stopped
    pub.close()
    check_log(path, dropped=22)


def test_the_in_process_writer_counts_the_same(tmp_path: Path) -> None:
    import contextlib

    path = tmp_path / "run.mcap"
    pub = Publisher(
        RunLog(path, library="test"),
        wall0_ns=10**9,
        period_ns=PERIOD_NS,
        capacity=16,
        threaded=True,
    )  # fmt: skip  (no thread started: the queue fills as with a stalled writer)

    @contextlib.contextmanager
    def stall() -> Any:
        yield
        pub.drain()

    for k in range(10):
        pub.sample(sample(k))
    pub.drain()
    pub.event(0.1, "overrun", "2 deadline(s) missed", {"missed": 2, "k": 12})
    with stall():
        for k in range(12, 50):
            pub.sample(sample(k))
    for k in range(50, 60):
        pub.sample(sample(k))
    assert pub.dropped == 23  # 16 slots, the overrun event took one
    pub.close()
    check_log(path, dropped=23)
    assert pub.misses == 2


def check_log(path: Path, *, dropped: int) -> None:
    topics = read_validated(path)
    ks = [s["k"] for s in topics["/tank/sample"]]
    gaps = sum(b - a - 1 for a, b in itertools.pairwise(ks))
    assert gaps == 2 + dropped  # the gaps are misses and drops together
    stats = topics["/tank/stats"][-1]
    assert stats["misses"] == 2 and stats["dropped"] == dropped
    data = read_run(path)
    assert loss_counts(data.events) == (2, None)
    timing = analyze_run(data).timing
    assert (timing.misses, timing.dropped, timing.lost) == (2, dropped, None)


def test_loss_counts_read_the_loop_and_the_dead_writer() -> None:
    events = [
        {"kind": "overrun", "details": {"missed": 3}},
        {"kind": "overrun", "details": {"missed": "x"}},  # hostile: ignored
        {"kind": "fault", "details": {"lost": 54, "samples_in_log": 265}},
        {"kind": "dropped", "details": {}},
    ]
    assert loss_counts(events) == (3, 54)


def test_analyze_shows_the_three_counts(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    path = tmp_path / "run.mcap"
    pub = Publisher(
        RunLog(path, library="test"), wall0_ns=10**9, period_ns=PERIOD_NS, capacity=4096,
        threaded=False,
    )  # fmt: skip
    for k in range(300):
        if k == 100:
            pub.event(1.0, "overrun", "5 deadline(s) missed", {"missed": 5, "k": 105})
        if 100 <= k < 105:
            continue
        pub.sample(sample(k))
    pub.event(3.0, "fault", "the log writer process (pid 1) was killed by SIGKILL", {"lost": 7})
    pub.close()
    read_validated(path)
    out = subprocess.run(
        [*tankctl_cmd, "analyze", str(path)], capture_output=True, text=True,
        env=subprocess_env, timeout=60,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    rows = {}
    for line in out.stdout.splitlines():
        cells = [c.strip() for c in line.strip("│ ").split("│")]
        if len(cells) == 2:
            rows[cells[0]] = cells[1]
    assert rows["missed deadlines"] == "5", out.stdout  # not the gaps in k: 5 here too
    assert rows["dropped samples (log queue full)"] == "0"
    assert rows["lost samples (log writer died)"] == "7"
