"""replay: the recorded measurements through the control code open-loop (docs/experiments.md)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from logged import run_logged
from mcap_check import read_validated

from tankctl.cli import main as cli
from tankctl.config import FaultSpec, RunConfig, load_gains, typedload
from tankctl.core.errors import UsageError
from tankctl.log.read import read_run
from tankctl.runtime.loop import Command
from tankctl.runtime.replay import replay

OPERATOR = [
    (100.0, Command("setpoint", 50.0)),
    (150.0, Command("manual")),  # bumpless hold
    (200.0, Command("output", 3.0)),
    (260.0, Command("auto")),  # MANUAL → AUTO: bumpless start of the law
    (300.0, Command("controller", "pid")),
    (350.0, Command("controller", "ntsmc")),
    (400.0, Command("setpoint", 45.0)),
]


@pytest.fixture(scope="module")
def busy_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Setpoint changes, MANUAL → AUTO, law switches, a disturbance, a short open-wire
    glitch (HOLD: the law is not fed) and a setpoint filter, in one sim log."""
    path, result = run_logged(
        tmp_path_factory.mktemp("replay") / "busy.mcap",
        OPERATOR,
        controller="ntsmc",
        setpoint_pct=40.0,
        duration_s=500.0,
        faults=[
            FaultSpec(kind="disturbance", t_s=320.0, duration_s=10.0, value=1.2),
            FaultSpec(kind="open_wire", t_s=420.0, duration_s=0.3),
        ],
        run=RunConfig(setpoint_filter_tau_s=5.0),
    )
    assert result.exit_code == 0 and result.trips == 0
    read_validated(path)
    return path


def test_replay_of_a_sim_log_reproduces_every_output(busy_log: Path) -> None:
    data = read_run(busy_log)
    s = data.samples
    modes = set(s["mode"])
    assert {"AUTO", "MANUAL"} <= modes and set(s["controller"]) == {"ntsmc", "pid"}
    assert (s["status"] == "SENSOR_FAULT").sum() == 3  # the glitch: held, not tripped
    result = replay(data)
    assert result.compared == int(np.isfinite(s["u_unclamped_v"]).sum()) > 3800
    assert result.notes == []
    for diff in (result.u_v, result.u_unclamped_v, result.s):
        assert diff.max_abs <= 1e-9
    # The replay ran the law exactly where the log did.
    assert np.array_equal(np.isfinite(result.replayed["u_v"]), np.isfinite(s["u_unclamped_v"]))


def test_replay_notices_other_gains_and_other_laws(busy_log: Path) -> None:
    data = read_run(busy_log)
    tuned = load_gains(data.run["gains"])[0]  # the set the log was made with
    retuned = typedload.replace(tuned, {"name": "retuned", "pid": {"kp": 2.0, "ki": 0.1}},
                                source="test")  # fmt: skip
    other = replay(data, gains=retuned)
    assert other.gains == "retuned"
    assert other.u_unclamped_v.max_abs > 0.1  # the PID stretch differs ...
    assert other.u_unclamped_v.t_max_s is not None and 300 <= other.u_unclamped_v.t_max_s < 500
    law = replay(data, controller="smc")
    assert law.u_v.max_abs > 0.1 and any("smc" in n for n in law.notes)
    # The paper's set has no PID: the log's switch to PID cannot be replayed with it.
    with pytest.raises(UsageError, match="switches to pid at 300 s"):
        replay(data, gains=load_gains("paper")[0])


def test_replay_command_match_and_differ(
    busy_log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = cli.main(["replay", str(busy_log)])
    out = capsys.readouterr().out
    assert code == 0 and "MATCH" in out and "max |Δ| 0" in out
    code = cli.main(["replay", str(busy_log), "--controller", "tsmc", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 1 and doc["match"] is False and doc["u_v"]["max_abs"] > 0.0


def test_a_tampered_log_does_not_match(busy_log: Path, tmp_path: Path) -> None:
    """A log whose outputs were not produced by these gains: the kind of check replay
    is for on a hardware log."""
    data = read_run(busy_log)
    data.samples["u_unclamped_v"] = data.samples["u_unclamped_v"] * (1 + 1e-6)
    result = replay(data)
    assert result.u_unclamped_v.max_abs > 1e-9


def test_replay_without_a_config_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from hostile_mcap import crafted

    path = crafted(tmp_path / "bare.mcap", [])  # samples, but no config.yaml attachment
    code = cli.main(["replay", str(path)])
    err = capsys.readouterr().err
    assert code == 1 and "no resolved config" in err and len(err.strip().splitlines()) == 1
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"\x89MCAP0\r\n")
    assert cli.main(["replay", str(empty)]) == 2  # no samples at all: nothing to replay
    assert "no valid samples" in capsys.readouterr().err
