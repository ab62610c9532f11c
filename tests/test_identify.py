"""FOPDT identification: two-point (Eq 28) and least squares, model files, step tests."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from logged import run_logged
from mcap_check import read_validated

from tankctl.analysis.identify import (
    Fopdt,
    least_squares,
    step_response,
    taylor_reduction,
    two_point,
)
from tankctl.analysis.model_file import load_model
from tankctl.cli import main as cli
from tankctl.config import GainSet, LawModel, Profile, load_gains, typedload
from tankctl.log.read import read_run
from tankctl.runtime.controller import Controller
from tankctl.runtime.lockstep import sim_plan, simulate
from tankctl.runtime.loop import Command
from tankctl.runtime.steptest import find_output_step

EQ29 = Fopdt(0.64, 35.0, 4.0)


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_least_squares_is_exact_on_a_noise_free_response() -> None:
    t = np.arange(0.0, 300.0, 0.1)
    y = step_response(t, Fopdt(0.8, 42.0, 3.3), 2.0, 0.5, 10.0)
    fit = least_squares(t, y, 2.0, t_step_s=10.0, y0=0.5, start=Fopdt(0.5, 20.0, 1.0))
    assert fit.gain == pytest.approx(0.8, rel=1e-6)
    assert fit.tau_s == pytest.approx(42.0, rel=1e-6)
    assert fit.dead_time_s == pytest.approx(3.3, rel=1e-6)


def test_the_reduction_is_eq32_for_eq31_but_eq30_is_not_that_of_eq29() -> None:
    eq32 = taylor_reduction(Fopdt(0.832, 45.5, 2.8))
    assert (eq32.a, eq32.b, eq32.c) == pytest.approx((0.379, 0.00785, 0.00653), rel=2e-3)
    eq29 = taylor_reduction(EQ29)
    assert (eq29.a, eq29.b, eq29.c) == pytest.approx((0.2786, 0.00714, 0.00457), rel=1e-3)
    assert eq29.b != pytest.approx(0.0061, rel=0.05)  # the paper's Eq 30 (docs/laws.md)
    with pytest.raises(ValueError, match="dead time"):
        taylor_reduction(Fopdt(0.64, 35.0, 0.0))


def test_identify_run_recovers_eq29_within_5_percent(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The Done-when check: a simulated open-loop step of the Eq 29 plant (noise, 12-bit)."""
    log, model, png = tmp_path / "step.mcap", tmp_path / "rig.yaml", tmp_path / "fit.png"
    plot = ["--plot", str(png)] if _mpl() else []
    code, out, err = run(capsys, "identify", "--run", "--single-step", "--log", str(log),
                         "-o", str(model), "--json", *plot)  # fmt: skip
    assert code == 0, err
    doc = json.loads(out)
    assert doc["step"]["u0_v"] == 0.0 and doc["step"]["u1_v"] == 3.5
    assert doc["step"]["t_s"] == pytest.approx(10.0)
    for fit in doc["fits"]:
        assert fit["gain"] == pytest.approx(0.64, rel=0.05), fit["method"]
        assert fit["tau_s"] == pytest.approx(35.0, rel=0.05), fit["method"]
        assert fit["dead_time_s"] == pytest.approx(4.0, rel=0.05), fit["method"]
        assert fit["rms_v"] < 0.005  # ~ the sensor noise and quantization
    # The step really ran through the runtime: MANUAL, logged, 0 V at the end.
    samples = read_validated(log)["/tank/sample"]
    assert {s["mode"] for s in samples} == {"MANUAL"}
    assert samples[0]["u_v"] == 0.0 and samples[-1]["u_v"] == 3.5
    if _mpl():
        assert png.read_bytes()[:4] == b"\x89PNG"

    # The model file: the sim loads its plant, the laws its model.
    mf, _ = load_model(str(model))
    assert mf.plant.gain == pytest.approx(0.64, rel=0.05)
    assert mf.model.c == pytest.approx(taylor_reduction(EQ29).c, rel=0.1)
    text = yaml.safe_load(model.read_text())
    profile = typedload.load(Profile, {"plant": text["plant"], "duration_s": 10})
    sim = simulate(sim_plan(controller="pid", setpoint_pct=40.0, duration_s=60.0,
                            plant=profile.plant))  # fmt: skip
    assert sim.result.exit_code == 0 and sim.samples["level_pct"][-1] > 10.0
    tuned, _ = load_gains("tuned")
    gains = typedload.replace(tuned, {"model": text["model"]}, source=str(model))
    assert isinstance(gains, GainSet) and isinstance(gains.model, LawModel)
    ctl = Controller(gains, sim.runtime.limits, "ntsmc")
    assert ctl.law.model == mf.model  # type: ignore[attr-defined]


def test_identify_a_manual_step_made_during_a_closed_loop_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An operator holds 40 % in AUTO, switches to MANUAL (holding the output), waits for
    the level to settle and steps the output up by 0.5 V: identification works from the
    level at the step, not from 0."""
    log, result = run_logged(
        tmp_path / "op.mcap",
        [(400.0, Command("manual")), (600.0, Command("output", 3.625))],
        controller="pid",
        setpoint_pct=40.0,
        duration_s=900.0,
        seed=3,
    )
    assert result.exit_code == 0
    step = find_output_step(read_run(log).samples)
    assert step.t_step_s == pytest.approx(600.0)
    assert step.u1_v == 3.625 and step.u0_v == pytest.approx(3.125, abs=0.02)
    assert step.y0_v == pytest.approx(2.0, abs=0.01)  # 40 %
    code, out, err = run(capsys, "identify", str(log), "--json")
    assert code == 0, err
    two_pt, lsq = json.loads(out)["fits"]
    assert lsq["gain"] == pytest.approx(0.64, rel=0.05)
    assert lsq["tau_s"] == pytest.approx(35.0, rel=0.05)
    assert lsq["dead_time_s"] == pytest.approx(4.0, rel=0.05)
    # The two-point method reads two crossing times of a 0.32 V response with 2 mV of
    # noise, and t_d = 1.5·t28 − 0.5·t63 amplifies their error: it is the rougher fit.
    assert two_pt["gain"] == pytest.approx(0.64, rel=0.01)
    assert two_pt["tau_s"] == pytest.approx(35.0, rel=0.05)
    assert two_pt["dead_time_s"] == pytest.approx(4.0, rel=0.2)
    assert lsq["rms_v"] <= two_pt["rms_v"]
    # A log without a MANUAL step says so in one line.
    plain, _ = run_logged(tmp_path / "auto.mcap", controller="pid", setpoint_pct=40.0,
                          duration_s=30.0)  # fmt: skip
    code, _, err = run(capsys, "identify", str(plain))
    assert code == 1 and "no output step in MANUAL" in err


def test_the_step_test_runs_with_the_safety_checks_active(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A plant whose steady level for the step is above HH (90 %): the test trips, the
    pump goes to 0 V and no model is fitted."""
    profile = tmp_path / "big.yaml"
    profile.write_text("plant: {model: fopdt, gain: 1.0, tau_s: 20.0, dead_time_s: 1.0}\n")
    log = tmp_path / "trip.mcap"
    code, out, _ = run(capsys, "identify", "--run", "--single-step", "--profile", str(profile),
                       "--u1", "5", "--log", str(log), "--duration", "200")  # fmt: skip
    assert code == 1 and "TRIPPED" in out
    samples = read_validated(log)["/tank/sample"]
    tripped = [s for s in samples if s["mode"] == "TRIPPED"]
    assert tripped and all(s["u_v"] == 0.0 for s in tripped)
    assert max(s["level_pct"] for s in samples) < 95.0


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["identify"], "give a log"),
        (["identify", "x.mcap", "--run"], "give a log"),
        (["identify", "--run", "--single-step", "--u1", "6"], "--u1 6: outside the output limits"),
        (["identify", "--run", "--single-step", "--u1", "0"], "no step"),
        (["identify", "--run", "--single-step", "--step-at", "400"], "--step-at"),
        (["identify", "--run", "--single-step", "--step-at", "0"], "after its start"),
        (["identify", "--run", "--single-step", "-o", "/nonexistent/m.yaml"], "does not exist"),
    ],
)
def test_identify_bad_input_is_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], needle: str
) -> None:
    code, _, err = run(capsys, *argv)
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1


def test_two_point_still_takes_y0_from_the_step_sample() -> None:
    t = np.arange(0.0, 400.0, 0.1)
    y = step_response(t, EQ29, 3.5, 0.0, 0.0)
    fit = two_point(t, y, 3.5)
    assert fit.gain == pytest.approx(0.64, rel=1e-3)
    assert fit.tau_s == pytest.approx(35.0, rel=0.01)


def _mpl() -> bool:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True
