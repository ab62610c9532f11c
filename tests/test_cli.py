"""``tankctl run`` as a user runs it: subprocesses, exit codes, one-line errors, signals."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from mcap_check import read_validated

LOCKSTEP = ["run", "--speed", "max", "--duration", "600", "--no-console", "--setpoint", "40"]


def run_cli(
    cmd: list[str], env: dict[str, str], *args: str, timeout: float = 60
) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*cmd, *args], capture_output=True, text=True, env=env, timeout=timeout)


def last_100_s(samples: list[dict[str, float]]) -> np.ndarray:
    return np.array([s["level_pct"] for s in samples if s["t_s"] >= 500.0])


@pytest.mark.parametrize(("law", "band_pct"), [("ntsmc", 0.5), ("pid", 0.5), ("tsmc", 1.0)])
def test_default_gains_regulate_on_the_virtual_tank(
    tmp_path: Path,
    tankctl_cmd: list[str],
    subprocess_env: dict[str, str],
    law: str,
    band_pct: float,
) -> None:
    log = tmp_path / f"{law}.mcap"
    out = run_cli(tankctl_cmd, subprocess_env, *LOCKSTEP, "--controller", law, "--log", str(log))
    assert out.returncode == 0, out.stderr
    samples = read_validated(log)["/tank/sample"]
    assert len(samples) == 6001
    assert all(0.0 <= s["u_v"] <= 5.0 for s in samples)
    assert np.max(np.abs(last_100_s(samples) - 40.0)) <= band_pct
    assert "samples 6001" in out.stdout and str(log) in out.stdout


def test_smc_stays_bounded(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    log = tmp_path / "smc.mcap"
    out = run_cli(tankctl_cmd, subprocess_env, *LOCKSTEP, "--controller", "smc", "--log", str(log))
    assert out.returncode == 0, out.stderr
    levels = last_100_s(read_validated(log)["/tank/sample"])
    assert np.all(np.isfinite(levels)) and np.max(np.abs(levels - 40.0)) < 2.0


@pytest.mark.parametrize("law", ["ntsmc", "tsmc", "smc"])
def test_paper_gains_run_bounded_in_a_limit_cycle(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str], law: str
) -> None:
    log = tmp_path / f"{law}.mcap"
    out = run_cli(
        tankctl_cmd,
        subprocess_env,
        *LOCKSTEP,
        "--controller",
        law,
        "--gains",
        "paper",
        "--log",
        str(log),
    )
    assert out.returncode == 0, out.stderr
    samples = read_validated(log)["/tank/sample"]
    levels = last_100_s(samples)
    amplitude = (levels.max() - levels.min()) / 2
    assert 2.0 < amplitude < 8.0  # the limit cycle docs/laws.md describes (±4–5 %)
    u = np.array([s["u_v"] for s in samples if s["t_s"] >= 500.0])
    assert u.min() == 0.0 and u.max() == 5.0  # the pump switches rail to rail


BAD = [
    (["--period", "-1"], "--period"),
    (["--period", "nan"], "--period"),
    (["--period", "0"], "--period"),
    (["--setpoint", "95"], "above the H alarm"),
    (["--setpoint", "inf"], "--setpoint"),
    (["--speed", "fast"], "--speed"),
    (["--controller", "lqr"], "unknown controller 'lqr'"),
    (["--gains", "nope"], "no gain set named 'nope'"),
    (["--rig", "missing.yaml"], "missing.yaml: rig file not found"),
    (["--profile", "nope"], "no profile named 'nope'"),
    (["--fault", "gremlin@3"], "unknown kind 'gremlin'"),
    (["--duration", "-5"], "--duration"),
]


@pytest.mark.parametrize(("args", "message"), BAD)
def test_bad_input_gets_one_line_and_exit_2_without_opening_the_rig(
    tmp_path: Path,
    tankctl_cmd: list[str],
    subprocess_env: dict[str, str],
    args: list[str],
    message: str,
) -> None:
    log = tmp_path / "never.mcap"
    base = [
        "run",
        "--speed",
        "max",
        "--duration",
        "10",
        "--setpoint",
        "40",
        "--no-console",
        "--log",
        str(log),
    ]
    out = run_cli(tankctl_cmd, subprocess_env, *base, *args)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert message in lines[0]
    assert "Traceback" not in out.stderr
    assert not log.exists()  # nothing was opened or written


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("controller: ntsmc\nperiod: 0.1\n", "period: unknown key"),
        ("period_s: fast\n", "period_s: expected a finite number"),
        ("period_s: [\n", "invalid YAML"),
    ],
)
def test_bad_run_config_file(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str], text: str, message: str
) -> None:
    cfg = tmp_path / "run.yaml"
    cfg.write_text(text)
    out = run_cli(tankctl_cmd, subprocess_env, "run", "--config", str(cfg), "--setpoint", "40")
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1
    assert message in out.stderr and str(cfg) in out.stderr


def test_nan_gain_file(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    gains = tmp_path / "g.yaml"
    gains.write_text("ntsmc: {h1: .nan}\n")
    out = run_cli(tankctl_cmd, subprocess_env, "run", "--gains", str(gains), "--setpoint", "40")
    assert out.returncode == 2
    assert "ntsmc.h1: expected a finite number, got nan" in out.stderr


def test_unwritable_log_is_refused_before_the_rig(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("")  # a file where a directory should be: unwritable even for root
    out = run_cli(
        tankctl_cmd,
        subprocess_env,
        "run",
        "--setpoint",
        "40",
        "--log",
        str(blocker / "x" / "run.mcap"),
    )
    assert out.returncode == 2
    assert "not writable" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_realtime_run_reports_lateness(
    tmp_path: Path,
    tankctl_cmd: list[str],
    subprocess_env: dict[str, str],
    load_tolerant_config: Path,
) -> None:
    log = tmp_path / "rt.mcap"
    out = run_cli(
        tankctl_cmd,
        subprocess_env,
        "run",
        "--config",
        str(load_tolerant_config),
        "--speed",
        "1",
        "--period",
        "0.01",
        "--duration",
        "2.5",
        "--setpoint",
        "40",
        "--no-console",
        "--log",
        str(log),
    )
    assert out.returncode == 0, out.stderr
    topics = read_validated(log)
    samples = topics["/tank/sample"]
    stats = topics["/tank/stats"]
    assert stats and all(st["lateness_us"]["p99"] is not None for st in stats)
    ks = [s["k"] for s in samples]
    misses = stats[-1]["misses"]
    # Every deadline 0..250 ran or was counted as missed (a stall near the end on a loaded
    # host misses the last ones: the loop then ends without running them).
    assert ks == sorted(set(ks)) and ks[-1] <= 250 and len(ks) + misses == 251
    # p99 is shown once a 1 s window holds 100 samples (cli.statuslines.P99_MIN_SAMPLES); a
    # window with a missed deadline on a loaded host holds 99 and shows p50/max.
    assert "late p50/p99/max" in out.stdout or "late p50/max" in out.stdout


# SIGINT / SIGTERM / SIGKILL: tests/test_fault_matrix.py (supervised and unsupervised)


def test_status_lines_keep_to_the_runs_clock_however_late_the_writer_starts(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The log writer process prints the status lines; one that started 1.5 s into the
    run (a loaded host) prints at once, then at 2, 3 … s of the run."""
    from tankctl.cli.statuslines import StatusLines
    from tankctl.log.schema import SAMPLE_FIELDS
    from tankctl.log.writerprocess import Drained

    def drain(t_s: float) -> Drained:
        row = dict.fromkeys(SAMPLE_FIELDS, 0.5)
        row.update(t_s=t_s, k=round(t_s / 0.1), mode="AUTO", controller="ntsmc", status="OK")
        sample = tuple(row[n] for n in SAMPLE_FIELDS)
        return Drained([sample], [], None, 0, 0, 0, 40.0, 0.0, ())

    lines = StatusLines(1.0, speed=1.0)
    printed = []
    for t_s in (1.5, 1.9, 2.0, 2.4, 3.7, 3.9, 4.0):
        lines.drained(drain(t_s))
        printed.append(capsys.readouterr().out.count("\n"))
    assert printed == [1, 0, 1, 0, 1, 0, 1]
