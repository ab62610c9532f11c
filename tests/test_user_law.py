"""Your own law (docs/laws-custom.md): the documented example, loaded as MODULE:CLASS,
runs through run, analyze, replay and the batch simulator like a built-in law; one
that raises or returns NaN trips the loop, 0 V."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from mcap_check import read_validated

import tankctl
from tankctl.cli.main import main

ROOT = Path(__file__).resolve().parent.parent

BROKEN = """
import math
from tankctl import LawOutput


class Raises:
    def __init__(self, limits):
        self.calls = 0

    def update(self, x):
        self.calls += 1
        if self.calls > 100:
            raise ZeroDivisionError("student's bug")
        return 3.0


class Nan:
    def __init__(self, limits):
        self.calls = 0

    def update(self, x):
        self.calls += 1
        return LawOutput(3.0, math.nan if self.calls > 100 else 3.0, 0.0)
"""


def documented_law() -> str:
    text = (ROOT / "docs" / "laws-custom.md").read_text(encoding="utf-8")
    (block,) = [b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "# my_law.py" in b]
    assert len(block.strip().splitlines()) <= 22  # "a 20-line example"
    return block


@pytest.fixture
def lab(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    (tmp_path / "my_law.py").write_text(documented_law())
    (tmp_path / "broken_laws.py").write_text(BROKEN)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("TANKCTL_HOME", str(tmp_path / "no-user-config"))
    monkeypatch.delenv("TANKCTL_RIG", raising=False)
    yield tmp_path
    for name in ("my_law", "broken_laws"):
        sys.modules.pop(name, None)


def test_a_user_law_runs_through_run_analyze_and_replay(
    lab: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = lab / "pi.mcap"
    args = ["run", "--controller", "my_law:MyPi", "--setpoint", "40", "--speed", "max"]
    assert (
        main([*args, "--duration", "400", "--no-console", "--no-supervisor", "--log", str(log)])
        == 0
    )
    out = capsys.readouterr().out
    assert "my_law:MyPi" in out and f"tankctl analyze {log}" in out
    topics = read_validated(log)
    samples = topics["/tank/sample"]
    assert {s["controller"] for s in samples} == {"my_law:MyPi"}
    assert abs(samples[-1]["level_pct"] - 40.0) < 1.0  # a PI regulates the sim tank
    assert all(0.0 <= s["u_v"] <= 5.0 for s in samples)

    assert main(["analyze", str(log), "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert metrics["info"]["controller"] == "my_law:MyPi"
    assert metrics["steps"][0]["rise_time_s"] > 0

    assert main(["replay", str(log), "--json"]) == 0  # the law as it is now reproduces the log
    replayed = json.loads(capsys.readouterr().out)
    assert replayed["compared"] == len(samples) and replayed["u_v"]["max_abs"] <= 1e-9


def test_the_console_script_finds_a_law_in_the_working_folder(
    lab: Path, subprocess_env: dict[str, str]
) -> None:
    # The console script's sys.path lacks the working folder (python -m would add it).
    script = Path(sys.executable).with_name("tankctl")
    if not script.exists():
        pytest.skip("no tankctl console script beside this interpreter")
    env = {**subprocess_env, "PYTHONPATH": ""}
    out = subprocess.run(
        [str(script), "run", "--controller", "my_law:MyPi", "--setpoint", "40", "--speed",
         "max", "--duration", "20", "--no-console", "--log", str(lab / "s.mcap")],
        cwd=lab, env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    read_validated(lab / "s.mcap")


@pytest.mark.parametrize(
    ("law", "why"),
    [("broken_laws:Raises", "student's bug"), ("broken_laws:Nan", "not finite")],
)
def test_a_user_law_that_raises_or_returns_nan_trips_with_0_v(
    lab: Path, law: str, why: str
) -> None:
    run = tankctl.run(
        controller=law, setpoint_pct=40, speed="max", duration_s=30, log=str(lab / "x.mcap")
    )
    assert run.exit_code == 1
    faults = [e["message"] for e in run.events if e["kind"] == "fault"]
    assert len(faults) == 1 and "control law failed" in faults[0] and why in faults[0]
    mode, u = run["mode"], run["u_v"]
    assert (mode[:100] == "AUTO").all() and (u[:100] == 3.0).all()
    assert (mode[100:] == "TRIPPED").all() and (u[100:] == 0.0).all()
    read_validated(lab / "x.mcap")


def test_bad_user_law_names_are_one_line_and_exit_2(
    lab: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = ["run", "--setpoint", "40", "--speed", "max", "--duration", "5", "--no-supervisor"]
    for name, message in [
        ("nosuch_module:Law", "cannot import nosuch_module"),
        ("my_law:Nope", "my_law has no 'Nope'"),
        ("lqr", "unknown controller 'lqr' (choose from ntsmc"),
    ]:
        assert main([*base, "--controller", name]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err
    assert not (lab / "runs").exists()  # nothing was opened or logged


def test_the_batch_simulator_runs_a_user_law_as_the_runtime_does(lab: Path) -> None:
    from tankctl.batch.sim import simulate_batch
    from tankctl.config import load_gains, load_profile, load_rig
    from tankctl.runtime.lockstep import sim_plan, simulate

    rig = load_rig("sim")[0]
    gains = load_gains("tuned-robust")[0]
    profile = load_profile("paper")[0]
    batch = simulate_batch(
        "my_law:MyPi", [gains], [rig.hardware.plant], rig=rig, profile=profile, duration_s=200
    )
    single = simulate(
        sim_plan(controller="my_law:MyPi", gains=gains, rig=rig, profile=profile, duration_s=200)
    )
    n = len(single.samples["u_v"])
    assert np.max(np.abs(batch.columns["u_v"][0, :n] - single.samples["u_v"])) < 1e-9
    broken = simulate_batch(
        "broken_laws:Nan", [gains], [rig.hardware.plant], rig=rig, profile=profile, duration_s=20
    )
    assert broken.tripped[0] and broken.columns["u_v"][0, -1] == 0.0


def test_the_operator_console_shows_a_user_law(lab: Path) -> None:
    import io

    from rich.console import Console

    from tankctl.console.live import ConsoleDriver
    from tankctl.console.snapshot import observe, static_from, take
    from tankctl.runtime.assembly import build_runtime
    from tankctl.runtime.clock import VirtualClock
    from tankctl.runtime.lockstep import sim_plan

    plan = sim_plan(controller="my_law:MyPi", setpoint_pct=40.0, duration_s=20.0)
    runtime, _ = build_runtime(plan, clock=VirtualClock())
    runtime.run()
    static = static_from(runtime, plan.gains.name, "", plan.speed)
    con = Console(file=io.StringIO(), width=120, height=40, record=True, color_system=None)
    driver = ConsoleDriver(runtime, static, console=con, keys=False, screen=False)
    observe(driver.trend, runtime)
    snap = take(runtime, static, driver.trend)
    assert snap.controller == "my_law:MyPi" and snap.gains == {}
    con.print(driver.frame())
    assert "MY_LAW:MYPI" in con.export_text()
