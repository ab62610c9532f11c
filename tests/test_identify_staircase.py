"""The staircase identification (``identify --run``): the per-point FOPDTs, the
whole-staircase FOPDT and √h tank with a dead zone, the choice, the model file.

Lock-step on the virtual tank with a fixed seed: every figure is deterministic, and
each is asserted against the plant the rig file builds."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest
from mcap_check import read_validated

from tankctl.analysis.model_file import load_model
from tankctl.analysis.tankfit import SqrtTank
from tankctl.cli import main as cli
from tankctl.config import load_rig
from tankctl.hal.sim.plants import torricelli_constants


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _identify(
    tmp: Path, capsys: pytest.CaptureFixture[str], rig: str, *extra: str
) -> tuple[dict, Path, Path, str]:  # type: ignore[type-arg]
    log, model = tmp / f"{rig}.mcap", tmp / f"{rig}.yaml"
    code, out, err = run(capsys, "identify", "--run", "--rig", rig, "--seed", "1",
                         "--log", str(log), "-o", str(model), "--json", *extra)  # fmt: skip
    assert code == 0, err
    return json.loads(out), log, model, err


def test_a_fopdt_tank_chooses_the_fopdt_and_recovers_k_t_l(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    doc, log, model, err = _identify(tmp_path, capsys, "sim")
    assert "at most 2006 s" in err  # the duration is said before the test starts
    assert doc["chosen"] == "fopdt"
    k = doc["fopdt"]
    assert k["gain"] == pytest.approx(0.64, rel=0.01)
    assert k["tau_s"] == pytest.approx(35.0, rel=0.02)
    assert k["dead_time_s"] == pytest.approx(4.0, abs=0.2)
    assert k["rms_v"] < 0.003  # the sensor's noise and quantization
    assert k["dead_zone_v"] < 0.01  # a linear tank: the fitted dead zone stays at 0
    assert doc["tank"]["rms_v"] > 10 * k["rms_v"]  # a √h tank cannot fit a linear one
    assert doc["ramp_v_per_s"] == 0.0 and k["ramp_dead_time_s"] is None  # no drive ramp
    ups = [p for p in doc["points"] if p["u1_v"] > p["u0_v"]]
    assert len(ups) >= 3 and len(doc["points"]) - len(ups) >= 1
    levels = [p["y1_v"] * 20.0 for p in doc["points"]]
    assert min(levels) < 30.0 and max(levels) > 55.0  # across the operating range
    for p in doc["points"]:
        assert p["gain"] == pytest.approx(0.64, rel=0.02)
        assert p["tau_s"] == pytest.approx(35.0, rel=0.03)
    loaded, _ = load_model(str(model))
    assert loaded.chosen == "fopdt" and len(loaded.points) == 5
    assert loaded.plant.gain == pytest.approx(0.64, rel=0.01)
    assert loaded.ramp_v_per_s == 0.0
    samples = read_validated(log)["/tank/sample"]
    assert {s["mode"] for s in samples} <= {"MANUAL", "STOPPED"}
    assert samples[0]["u_v"] == 0.0 and samples[-1]["u_v"] == 3.25  # the last level


def test_a_sqrt_tank_with_a_dead_zone_chooses_it_and_recovers_the_dead_zone(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    png = tmp_path / "staircase.png"
    plot = ["--plot", str(png)] if importlib.util.find_spec("matplotlib") else []
    doc, log, model, _ = _identify(tmp_path, capsys, "sim-real", *plot)
    if plot:
        assert png.read_bytes()[:4] == b"\x89PNG"
    rig, _ = load_rig("sim-real")
    area, k_pump, k_valve, _dead = torricelli_constants(rig.hardware.plant)  # type: ignore[union-attr]
    true = SqrtTank(0.8, k_pump / area, k_valve / area, 0.0)
    assert doc["chosen"] == "sqrt-dead-zone"
    t = doc["tank"]
    assert t["dead_zone_v"] == pytest.approx(0.8, abs=0.15)
    assert t["inflow_per_s"] == pytest.approx(true.inflow_per_s, rel=0.05)
    assert t["outflow_per_s"] == pytest.approx(true.outflow_per_s, rel=0.05)
    assert t["rms_v"] < 0.2 * doc["fopdt"]["rms_v"]
    # The drive's 0.5 V/s ramp is seen, and the tank's dead time is then its own.
    assert doc["ramp_v_per_s"] == pytest.approx(0.5, rel=0.15)
    assert t["ramp_v_per_s"] == doc["ramp_v_per_s"]
    assert t["dead_time_s"] == pytest.approx(_dead, abs=0.5)
    # The local gains: each step's FOPDT against the true tank's Δy/Δu for that step
    # (0.19 at the bottom, 1.7 at the top: nine times apart).
    for p in doc["points"]:
        assert p["gain"] == pytest.approx(true.local_gain(p["u0_v"], p["u1_v"]), rel=0.05)
    fitted = SqrtTank(t["dead_zone_v"], t["inflow_per_s"], t["outflow_per_s"], 0.0)
    for p in doc["points"]:
        assert fitted.local_gain(p["u0_v"], p["u1_v"]) == pytest.approx(
            true.local_gain(p["u0_v"], p["u1_v"]), rel=0.05
        )
    loaded, _ = load_model(str(model))
    assert loaded.chosen == "sqrt-dead-zone" and loaded.tank is not None
    assert loaded.tank.dead_zone_v == pytest.approx(t["dead_zone_v"], rel=1e-5)
    assert loaded.ramp_v_per_s == pytest.approx(doc["ramp_v_per_s"], rel=1e-5)
    assert loaded.tank.as_sim()[1].ramp_v_per_s == loaded.ramp_v_per_s
    middle = doc["points"][len(doc["points"]) // 2]
    assert loaded.plant.gain == pytest.approx(middle["gain"], rel=1e-5)  # the local FOPDT
    read_validated(log)


def test_a_staircase_log_fits_again_and_a_step_not_settled_is_said(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "short.mcap"
    code, out, _ = run(capsys, "identify", "--run", "--levels", "2,3,4,3", "--min-hold",
                       "20", "--max-hold", "60", "--seed", "2", "--log", str(log))  # fmt: skip
    assert code == 0
    assert "at most 246 s" in out and "steps [1, 2, 3, 4] not settled within 60 s" in out
    assert "chosen: fopdt" in out
    code, again, _ = run(capsys, "identify", str(log), "--staircase")
    assert code == 0 and again.splitlines()[-1] == out.splitlines()[-1]
    read_validated(log)


@pytest.mark.skipif(not importlib.util.find_spec("matplotlib"), reason="needs matplotlib")
def test_the_staircase_figure_shows_every_fit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``identify LOG --staircase --plot F.svg`` (the figure of docs/commissioning.md):
    the measured level and output, both whole-staircase fits and one FOPDT per step,
    each labelled with its K, T, t_d."""
    import xml.etree.ElementTree as ET

    log, svg = tmp_path / "short.mcap", tmp_path / "stairs.svg"
    code, _, _ = run(capsys, "identify", "--run", "--levels", "2,3.5", "--seed", "2",
                     "--log", str(log))  # fmt: skip
    assert code == 0
    code, out, _ = run(capsys, "identify", str(log), "--staircase", "--plot", str(svg))
    assert code == 0 and f"plot written: {svg}" in out
    root = ET.parse(svg).getroot()  # a valid SVG document
    assert root.tag.endswith("svg")
    text = "".join(root.itertext())
    for needle in ("measured", "FOPDT over the staircase", "√h + dead zone", "per-step FOPDT",
                   "pump u (V)", "level (% of span)"):  # fmt: skip
        assert needle in text, needle
    assert text.count("K 0.64, T 35 s") == 2  # one label per step: the sim's Eq 29 at each


def test_old_model_files_load_and_bad_ones_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for name in ("eq29", "eq31"):
        loaded, _ = load_model(name)
        assert loaded.chosen == "fopdt" and loaded.tank is None and loaded.points == ()
    base = (
        "plant: {model: fopdt, gain: 0.64, tau_s: 35, dead_time_s: 4}\n"
        "model: {a: 0.28, b: 0.007, c: 0.0046}\n"
    )
    for body, needle in (
        ("chosen: sqrt-dead-zone\n", "needs a tank"),
        ("chosen: sqrt\n", "chosen"),
        ("tank: {dead_zone_v: 0.8, inflow_per_s: 0.03, outflow_per_s: 0.07, x: 1}\n",
         "unknown key"),
        ("tank: {dead_zone_v: 6, inflow_per_s: 0.03, outflow_per_s: 0.07}\n", "dead_zone_v"),
        ("points: [{u0_v: 1, u1_v: 1, y0_v: 0, y1_v: 0, gain: 1, tau_s: 1, dead_time_s: 1}]\n",
         "not a step"),
    ):  # fmt: skip
        bad = tmp_path / "bad.yaml"
        bad.write_text(base + body)
        code, _, err = run(capsys, "tune", "--from-model", str(bad))
        assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["identify", "--run", "--levels", "2,6"], "--levels 6: outside the output limits"),
        (["identify", "--run", "--levels", "2,x"], "expected volts"),
        (["identify", "--run", "--levels", "2,2"], "equal"),
        (["identify", "--run", "--levels", "2"], "at least two"),
        (["identify", "--run", "--min-hold", "90", "--max-hold", "60"], "--min-hold"),
        (["identify", "--run", "--max-hold", "5"], "--max-hold"),
        (["identify", "x.mcap", "--single-step"], "--single-step goes with --run"),
        (["identify", "--run", "--staircase"], "--staircase reads a log"),
        (["identify", "--run", "--u1", "4"], "--u1 is for --single-step"),
    ],
)
def test_staircase_bad_input_is_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], needle: str
) -> None:
    code, _, err = run(capsys, *argv)
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err


def test_the_fitted_tank_as_a_virtual_tank_gives_the_same_fit_again(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``TankModel.as_sim``: the model file's √h tank built as the virtual tank's plant
    and pump drive; its own staircase fits back to it (the conversion is the inverse
    of the rig file's calibration)."""

    import yaml

    from tankctl.config import typedload

    doc, _, model, _ = _identify(tmp_path, capsys, "sim-real")
    mf, _ = load_model(str(model))
    assert mf.tank is not None
    plant, actuator = mf.tank.as_sim()
    assert plant.identified_gain == pytest.approx(0.64, rel=0.02)  # sim-real's calibration
    assert plant.identified_tau_s == pytest.approx(35.0, rel=0.02)
    root = Path(__file__).resolve().parent.parent
    rig = yaml.safe_load((root / "hardware" / "sim-real.yaml").read_text())
    rig["name"] = "refit"
    rig["hardware"]["plant"] = typedload.to_plain(plant)
    rig["hardware"]["actuator"] = typedload.to_plain(actuator)
    path = tmp_path / "refit.yaml"
    path.write_text(yaml.safe_dump(rig))
    again, _, _, _ = _identify(tmp_path, capsys, str(path))
    assert again["chosen"] == "sqrt-dead-zone"
    for key in ("inflow_per_s", "outflow_per_s", "dead_time_s"):
        assert again["tank"][key] == pytest.approx(doc["tank"][key], rel=0.03), key
    # The ramp shows in a few seconds of each step only: it comes back within 15 %.
    assert again["tank"]["ramp_v_per_s"] == pytest.approx(doc["tank"]["ramp_v_per_s"], rel=0.15)
    assert again["tank"]["dead_zone_v"] == pytest.approx(doc["tank"]["dead_zone_v"], abs=0.05)


def test_a_drive_ramp_is_identified_apart_from_the_dead_time_and_tune_simulates_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An FOPDT tank (K 0.85, T 50 s, t_d 4 s) behind a 1.0 V dead zone and a 0.25 V/s
    VFD ramp: the staircase shows the ramp (each step's dead time grows with its size),
    the fit gives it and the dead time without it; ``plant:`` keeps the dead time with
    the ramp's delay in it (the laws' linear model), and tune simulates the model's
    FOPDT behind the identified ramp without being told it (no ``--rig``)."""
    import argparse

    import yaml

    from tankctl.batch.commissioning import around_models, ramp_of
    from tankctl.batch.plantset import parse_weighted_plants

    root = Path(__file__).resolve().parent.parent
    rig = yaml.safe_load((root / "hardware" / "sim.yaml").read_text())
    rig["name"] = "slow-drive"
    rig["hardware"]["plant"].update(gain=0.85, tau_s=50.0, dead_time_s=4.0)
    rig["hardware"]["actuator"] = {"dead_zone_v": 1.0, "ramp_v_per_s": 0.25, "full_scale_v": 5.0}
    rig["hardware"]["sensor"]["noise_rms_v"] = 0.005
    path = tmp_path / "slow-drive.yaml"
    path.write_text(yaml.safe_dump(rig))
    doc, _, model, _ = _identify(tmp_path, capsys, str(path))
    assert doc["chosen"] == "fopdt"
    k = doc["fopdt"]
    assert doc["ramp_v_per_s"] == pytest.approx(0.25, rel=0.15)
    assert k["ramp_dead_time_s"] == pytest.approx(4.0, abs=0.5)
    assert k["dead_time_s"] > k["ramp_dead_time_s"] + 1.5  # the ramp's delay folded in
    assert k["dead_zone_v"] == pytest.approx(1.0, abs=0.05)
    mf, _ = load_model(str(model))
    assert mf.ramp_v_per_s == pytest.approx(doc["ramp_v_per_s"], rel=1e-5)
    assert mf.plant.dead_time_s == pytest.approx(k["dead_time_s"], rel=1e-5)
    args = argparse.Namespace(uncertainty=None, rig=None, output=None, gains=None)
    plants, around = around_models(parse_weighted_plants(str(model)), args)
    assert around is not None and around.actuators is not None
    assert len(around.actuators) == len(plants)
    assert {a.ramp_v_per_s for a in around.actuators} == {mf.ramp_v_per_s}
    assert plants[0][1].dead_time_s == pytest.approx(mf.ramp_dead_time_s)  # type: ignore[union-attr]
    assert ramp_of(args, mf) == mf.ramp_v_per_s
