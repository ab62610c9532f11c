"""Smith predictor: the correction, the controller hook, flags and files (its batch
parity test is in tests/test_batch.py)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from tankctl.config import PredictorModel, load_gains, load_rig
from tankctl.control.predictor import SmithPredictor
from tankctl.core.errors import ConfigError, UsageError
from tankctl.runtime.lockstep import sim_plan, simulate
from tankctl.runtime.loop import Command
from tankctl.runtime.plan import plan_run

RIG = load_rig("sim")[0]
EQ29 = PredictorModel(gain=0.64, tau_s=35.0, dead_time_s=4.0)


def test_correction_is_the_undelayed_minus_the_delayed_model() -> None:
    p = SmithPredictor(EQ29, 0.1)
    assert p.correction(0.0, 0.1) == 0.0  # first cycle: nothing applied yet
    c = [p.correction(3.0, 0.1) for _ in range(40)]
    # Until the dead time has passed the delayed model has not moved: c is the fast one.
    assert c[38] == pytest.approx(1.92 * (1 - np.exp(-3.9 / 35)), rel=1e-3)
    for _ in range(8000):
        last = p.correction(3.0, 0.1)
    assert abs(last) < 1e-9  # both models at rest at the same level


def test_predictor_changes_what_the_law_sees() -> None:
    gains = load_gains("tuned")[0]
    plain = simulate(sim_plan(controller="ntsmc", gains=gains, profile="paper")).samples
    plan = dataclasses.replace(
        sim_plan(controller="ntsmc", gains=gains, profile="paper"), predictor=EQ29
    )
    smith = simulate(plan).samples
    assert not np.allclose(plain["u_v"], smith["u_v"])
    late = smith["t_s"] >= 500
    assert np.max(np.abs(smith["level_pct"][late & (smith["t_s"] < 600)] - 40.0)) < 0.5


def test_manual_to_auto_restarts_the_models_without_a_bump() -> None:
    from tankctl.runtime.assembly import build_runtime
    from tankctl.runtime.clock import VirtualClock
    from tankctl.runtime.loop import Commands

    class Script(Commands):
        def __init__(self, runtime_box: list[object]) -> None:
            super().__init__()
            self.box = runtime_box
            self.sent: set[str] = set()

        def empty(self) -> bool:
            rt = self.box[0]
            t = rt.t_s  # type: ignore[attr-defined]
            return not ((t >= 300 and "m" not in self.sent) or (t >= 400 and "a" not in self.sent))

        def drain(self, limit: int | None = None) -> list[Command]:
            rt = self.box[0]
            t = rt.t_s  # type: ignore[attr-defined]
            if t >= 400 and "a" not in self.sent:
                self.sent.add("a")
                return [Command("auto")]
            self.sent.add("m")
            return [Command("manual", 2.5)]

    box: list[object] = []
    plan = dataclasses.replace(
        sim_plan(controller="pid", setpoint_pct=40.0, duration_s=600.0), predictor=EQ29
    )
    runtime, _ = build_runtime(plan, clock=VirtualClock(), commands=Script(box))
    box.append(runtime)
    runtime.publisher.kept = []
    runtime.run()
    rows = runtime.publisher.kept
    u = {round(r[0], 1): r[6] for r in rows}
    assert u[399.9] == 2.5
    assert abs(u[400.0] - 2.5) < 0.05  # PID bumpless start, the predictor restarted at 2.5 V


def test_plan_resolves_the_model_from_the_rig_or_a_file(tmp_path: Path) -> None:
    plan = plan_run(
        controller="ntsmc",
        setpoint_pct=40.0,
        duration_s=1.0,
        speed="max",
        predictor="smith",
        log_enabled=False,
    )
    assert plan.predictor == EQ29
    assert plan.resolved()["effective"]["predictor"]["dead_time_s"] == 4.0
    model = tmp_path / "model.yaml"
    model.write_text("method: two-point\npredictor: {gain: 0.7, tau_s: 40.0, dead_time_s: 3.5}\n")
    plan = plan_run(
        controller="ntsmc",
        setpoint_pct=40.0,
        duration_s=1.0,
        speed="max",
        predictor="smith",
        predictor_model=str(model),
        log_enabled=False,
    )
    assert plan.predictor == PredictorModel(0.7, 40.0, 3.5)
    none = plan_run(
        controller="ntsmc", setpoint_pct=40.0, duration_s=1.0, speed="max", log_enabled=False
    )
    assert none.predictor is None


def test_bad_model_files_are_one_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("predictor: {gain: -1, tau_s: 40.0, dead_time_s: 3.5}\n")
    with pytest.raises(ConfigError, match=r"predictor\.gain"):
        plan_run(
            controller="ntsmc",
            setpoint_pct=40.0,
            duration_s=1.0,
            speed="max",
            predictor="smith",
            predictor_model=str(bad),
            log_enabled=False,
        )
    empty = tmp_path / "empty.yaml"
    empty.write_text("K: 0.64\n")
    with pytest.raises(ConfigError, match="no 'predictor:' section"):
        plan_run(
            controller="ntsmc",
            setpoint_pct=40.0,
            duration_s=1.0,
            speed="max",
            predictor="smith",
            predictor_model=str(empty),
            log_enabled=False,
        )
    with pytest.raises(UsageError, match="--predictor-model: only with --predictor smith"):
        plan_run(
            controller="ntsmc",
            setpoint_pct=40.0,
            duration_s=1.0,
            speed="max",
            predictor_model=str(empty),
            log_enabled=False,
        )


def test_run_command_with_the_predictor(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    import subprocess

    from mcap_check import read_validated

    log = tmp_path / "smith.mcap"
    out = subprocess.run(
        [
            *tankctl_cmd,
            "run",
            "--controller",
            "ntsmc",
            "--setpoint",
            "40",
            "--speed",
            "max",
            "--duration",
            "60",
            "--predictor",
            "smith",
            "--log",
            str(log),
            "--no-console",
        ],
        capture_output=True,
        text=True,
        env=subprocess_env,
        timeout=60,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert "Smith predictor" in out.stdout
    assert len(read_validated(log)["/tank/sample"]) == 601
    import json

    from mcap.reader import make_reader

    with open(log, "rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert json.loads(meta["run"]["predictor"]) == {"gain": 0.64, "tau_s": 35.0, "dead_time_s": 4.0}
