"""The benchmark's bookkeeping (issue 7): slices alternate baseline and tankctl, their
samples are pooled, misses count as late. The timed runs themselves are replaced here:
their figures are measured by ``tankctl bench``, never asserted."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import tankctl.cli.bench as bench


def test_over_counts_misses_as_late() -> None:
    base = np.array([1.0, 50.0, 150.0, np.nan])  # a NaN is a missed deadline
    assert bench._over(base, 100.0) == pytest.approx(50.0)
    tk = np.array([1.0, 50.0, 150.0])  # tankctl's samples have no row for a miss
    assert bench._over(tk, 100.0, misses=1) == pytest.approx(50.0)
    assert math.isnan(bench._over(np.array([]), 100.0))


def test_slices_alternate_and_pool(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    order: list[str] = []

    def baseline(period_s: float, duration_s: float) -> np.ndarray:
        order.append(f"B{duration_s:g}")
        return np.full(3, float(len(order)))

    def tankctl(args: list[str], log: Path, *, tty: bool) -> dict[str, Any]:
        order.append(f"T{args[args.index('--duration') + 1]}")
        i = len(order)
        return {
            "exit_code": 1 if i == 3 else 0,
            "lateness_us": [float(i)] * 2,
            "publish_us": [0.5] * 2,
            "samples": 2,
            "misses": 1,
            "dropped": 0,
            "console": True,
        }

    monkeypatch.setattr(bench, "_run_baseline", baseline)
    monkeypatch.setattr(bench, "_tankctl_run", tankctl)
    phases: list[bench.Phase] = []
    base, run = bench._interleaved(
        "rt100", 0.01, 120.0, 3, tmp_path, phases, lambda _: None, tty=True
    )
    assert order == ["B40", "T40", "T40", "B40", "B40", "T40"]  # ABBA: same share of each hour
    assert base.tolist() == [1.0] * 3 + [4.0] * 3 + [5.0] * 3
    assert run["lateness_us"].tolist() == [2.0, 2.0, 3.0, 3.0, 6.0, 6.0]
    assert (run["samples"], run["misses"], run["exit_code"]) == (6, 3, 1)
    assert [p.name for p in phases].count("rt100_baseline") == 3


def test_the_table_has_every_figure_with_its_target() -> None:
    rt100 = {
        "duration_s": 600.0, "console": True, "exit_code": 0, "misses": 3, "dropped": 0,
        "samples": 59997, "p50_us": 3.0, "p99_us": 40.0, "p999_us": 2000.0, "max_us": 9000.0,
        "baseline_misses": 4, "baseline_p50_us": 3.0, "baseline_p99_us": 32.0,
        "baseline_p999_us": 2500.0, "baseline_max_us": 9500.0, "publish_p50_us": 4.0,
        "publish_p99_us": 12.0, "slices": 5, "late_100us_pct": 0.8,
        "baseline_late_100us_pct": 0.7, "late_1ms_pct": 0.2, "baseline_late_1ms_pct": 0.15,
        "p99_ratio": 1.25, "p999_ratio": 0.8,
    }  # fmt: skip
    res = {
        "machine": {"cpu": "cpu", "cpus": 2, "platform": "linux", "python": "3.11",
                    "load_avg": [0.1, 0.1, 0.1]},
        "started_utc": "2026-12-13T00:00:00Z",
        "law_update_us": {"ntsmc": 0.9},
        "python_ms": 20.0, "help_ms": 30.0, "first_cycle_ms": 260.0,
        "lockstep_10hz_s": 0.13, "lockstep_100hz_s": 1.2,
        "rt100": rt100,
        "rt1k": {"duration_s": 60.0, "misses": 500, "dropped": 0, "missed_pct": 0.8,
                 "baseline_missed_pct": 0.4, "p99_us": 30.0, "baseline_p99_us": 6.0,
                 "missed_ratio": 2.0},
        "phases": [{"name": "rt100_tankctl", "wall_s": 1.0, "steal_pct": 0.1, "load_1min": 0.1},
                   {"name": "rt100_tankctl", "wall_s": 1.0, "steal_pct": 0.3, "load_1min": 0.1}],
    }  # fmt: skip
    text = bench.markdown(res)
    assert "alternate in 5 slices" in text
    assert (
        "| 100 Hz: cycles later than 100 µs / 1 ms (a miss counts as late) | 0.80 % / 0.200 %"
        in text
    )
    assert "40 / 2000 → 1.25× / 0.80×" in text
    assert "(steal 0.3 %)" in text  # the worst slice
    for target in bench.TARGETS.values():
        assert target in text


def test_the_1khz_console_figure_and_the_1ms_ratio_are_in_the_table() -> None:
    base = 100.0 * 3 / 60_000
    run = {"samples": 59_994, "misses": 6, "dropped": 0, "console": True,
           "lateness_us": np.array([3.0, 5.0, 900.0])}  # fmt: skip
    c = bench._rt1k(60.0, np.array([1.0] * 59_997 + [np.nan] * 3), run)
    assert c["missed_pct"] == pytest.approx(0.01) and c["baseline_missed_pct"] == pytest.approx(
        base
    )
    assert c["missed_ratio"] == pytest.approx(2.0)
    rows = bench._console_1k_rows({"rt1k_console": c}, lambda name: "")
    assert rows == [
        (
            "1 kHz with logging + console, 60 s: missed fraction",
            "0.010 % → 2.00× (dropped 0)",
            "0.005 %",
            "≤ 1.5× (issue 17)",
        )
    ]
    assert bench._console_1k_rows({}, lambda name: "") == []  # older results files
    assert bench._ratio(0.3, 0.2) == "1.50×" and bench._ratio(0.3, 0.0) == "baseline 0"


def test_the_heartbeat_edge_is_measured_and_shown() -> None:
    """The figures are measured (reported by ``tankctl bench``), not asserted: only that each
    is a time and that the table shows them."""
    from tankctl.cli.benchrelay import heartbeat_edge_us, heartbeat_row

    figures = heartbeat_edge_us()
    for name in ("sim", "daqmx", "daqmx_readback"):
        value = figures[name]
        assert value is not None and 0.0 < value < 1e4
    row = heartbeat_row(figures)
    assert row[0].startswith("heartbeat edge per cycle") and row[1].startswith("sim ")
    assert bench._heartbeat_rows({}) == []


def test_the_100hz_arms_with_status_lines_and_foxglove_are_rows_of_their_own() -> None:
    run = {"samples": 2_998, "misses": 2, "dropped": 0, "exit_code": 0,
           "lateness_us": np.array([3.0] * 2_900 + [2_000.0] * 98)}  # fmt: skip
    base = np.array([2.0] * 2_970 + [1_500.0] * 29 + [np.nan])
    arm = bench._rt100_arm(30.0, base, run)
    assert arm["misses"] == 2 and arm["baseline_misses"] == 1
    assert arm["late_1ms_pct"] == pytest.approx(100.0 * 100 / 3_000)
    rows = bench._arm_rows({"rt100_arms": {"status lines + --foxglove (no viewer)": arm}})
    assert len(rows) == 1
    figure, measured, baseline, _ = rows[0]
    assert figure.startswith("100 Hz, logging + status lines + --foxglove (no viewer), 30 s")
    assert measured.endswith("3.333 %; 2 (dropped 0)") and baseline.endswith("; 1")
    assert bench._arm_rows({}) == []  # results from before the arms
