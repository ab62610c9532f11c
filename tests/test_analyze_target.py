"""analyze: IAE against the operator's target is the headline, the path the law sees
(a setpoint ramp or filter) a second, labelled figure; in the table, --json and compare."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from logged import run_logged
from mcap_check import read_validated

from tankctl.analysis.steps import target_pct
from tankctl.cli import main as cli


@pytest.fixture(scope="module")
def ramp_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, np.ndarray]]:
    path = tmp_path_factory.mktemp("ramp") / "ramp.mcap"
    _, result = run_logged(path, controller="pid", gains="tuned", profile="paper-ramp")
    assert result.exit_code == 0
    msgs = read_validated(path)["/tank/sample"]
    cols = {k: np.array([m[k] for m in msgs], dtype=float)
            for k in ("t_s", "setpoint_pct", "level_pct", "level_v", "e_v")}  # fmt: skip
    return path, cols


def test_ramp_iae_against_target_and_path_differ(
    ramp_log: tuple[Path, dict[str, np.ndarray]], capsys: pytest.CaptureFixture[str]
) -> None:
    path, s = ramp_log
    assert cli.main(["analyze", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # Independent of tankctl's metrics: the target is the profile's schedule (40 % from
    # 0 s, 50 % from 600 s), the path the logged setpoint the law saw; ZOH rectangles.
    t = s["t_s"]
    target_v = np.where(t >= 600.0 - 1e-9, 50.0, 40.0) / 20.0
    dt = np.append(np.diff(t), 0.0)
    iae_target = float(np.sum(np.abs(target_v - s["level_v"]) * dt))
    iae_path = float(np.sum(np.abs(s["e_v"]) * dt))
    assert doc["errors"]["iae_v_s"] == pytest.approx(iae_target, rel=1e-9)
    assert doc["path_errors"]["iae_v_s"] == pytest.approx(iae_path, rel=1e-9)
    # 0 → 40 % at 0.1 %/s takes 400 s: the target error is an order of magnitude larger.
    assert iae_target > 300.0 and iae_path < 0.1 * iae_target

    assert cli.main(["analyze", str(path)]) == 0
    out = capsys.readouterr().out
    target_row = next(line for line in out.splitlines() if "e = target − level" in line)
    path_row = next(line for line in out.splitlines() if "setpoint path the law sees" in line)
    assert f"{iae_target:.3f} V·s" in target_row
    assert f"{iae_path:.3f} V·s" in path_row and "= target" not in path_row

    assert cli.main(["compare", str(path), str(path), "--json"]) == 0
    docs = json.loads(capsys.readouterr().out)
    assert [d["errors"]["iae_v_s"] for d in docs] == [doc["errors"]["iae_v_s"]] * 2
    assert cli.main(["compare", str(path), str(path)]) == 0
    out = capsys.readouterr().out
    assert "IAE (target)" in out and "IAE (setpoint path)" in out


def test_steps_path_equals_target(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path, result = run_logged(tmp_path / "steps.mcap", controller="pid", gains="tuned",
                              setpoint_pct=30.0, duration_s=120.0)  # fmt: skip
    assert result.exit_code == 0
    read_validated(path)
    assert cli.main(["analyze", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["errors"]["iae_v_s"] == doc["path_errors"]["iae_v_s"] > 0.0
    assert cli.main(["analyze", str(path)]) == 0
    assert "(no ramp/filter: = target)" in capsys.readouterr().out


def test_target_is_the_last_setpoint_applied() -> None:
    t = np.arange(0.0, 5.0, 1.0)
    path = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    assert target_pct(t, path, [(1.0, 40.0), (3.0, 10.0)]).tolist() == [0.0, 40, 40, 10, 10]
