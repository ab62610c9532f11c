"""Commissioning a rig that is not Eq 29: identify --run → tune --plants MODEL.yaml → run,
as a user types it; the model file's uncertainty corners; --from-model; bad input."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from mcap_check import read_validated

from tankctl.analysis.model_file import load_model
from tankctl.analysis.model_gains import model_plant
from tankctl.batch.commissioning import default_gains_name
from tankctl.batch.plantset import PAPER_UNCERTAINTY, uncertain_plants
from tankctl.cli import main as cli
from tankctl.config import FopdtPlant, load_gains

ROOT = Path(__file__).resolve().parent.parent


def _rig(tmp_path: Path, gain: float, tau_s: float, dead_s: float) -> Path:
    text = (ROOT / "hardware" / "sim.yaml").read_text()
    old = "gain: 0.64\n    tau_s: 35.0\n    dead_time_s: 4.0"
    assert old in text
    rig = tmp_path / "rig-b.yaml"
    rig.write_text(
        text.replace(old, f"gain: {gain}\n    tau_s: {tau_s}\n    dead_time_s: {dead_s}")
    )
    return rig


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture(scope="module")
def commissioned(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("rig")
    rig = _rig(tmp, 0.85, 25.0, 6.0)
    model, gains = tmp / "m.yaml", tmp / "g.yaml"
    assert cli.main(["identify", "--run", "--rig", str(rig), "--log", str(tmp / "step.mcap"),
                     "-o", str(model)]) == 0  # fmt: skip
    # A reduced budget keeps CI fast; the default (600) is measured in docs/commissioning.md.
    # The paper profile (a staircase model file's own staircase: test_commissioning_staircase).
    assert cli.main(["tune", "--plants", str(model), "-o", str(gains), "--budget", "20",
                     "--profile", "paper", "--no-progress"]) == 0  # fmt: skip
    return {"rig": rig, "model": model, "gains": gains, "dir": tmp}


def test_identify_tune_run_end_to_end(
    commissioned: dict[str, Path], tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    model, _ = load_model(str(commissioned["model"]))
    assert model.plant.gain == pytest.approx(0.85, rel=0.03)
    assert model.plant.tau_s == pytest.approx(25.0, rel=0.03)
    assert model.plant.dead_time_s == pytest.approx(6.0, rel=0.05)
    gains, _ = load_gains(str(commissioned["gains"]))
    assert gains.model == model.model  # the laws run on the identified model
    assert gains.smcr is not None and gains.smcr.dead_time_s == model.plant.dead_time_s
    rec = gains.provenance["ntsmc"]
    assert rec["model_file"] == str(commissioned["model"])
    assert rec["uncertainty"] == PAPER_UNCERTAINTY.describe()
    assert len(rec["plants"]) == 5 and rec["plants"][0] == str(commissioned["model"])
    assert rec["evaluations"] == 20 and rec["popsize"] == 20
    assert rec["objective"]["value"] <= rec["objective"]["start_value"] + 1e-12
    assert gains.provenance["pid"]["tool"] == "tankctl tune --from-model"

    log = commissioned["dir"] / "run.mcap"
    out = subprocess.run(
        [*tankctl_cmd, "run", "--rig", str(commissioned["rig"]), "--gains",
         str(commissioned["gains"]), "--profile", "paper", "--speed", "max", "--no-console",
         "--log", str(log)],
        capture_output=True, text=True, env=subprocess_env, timeout=120, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    samples = read_validated(log)["/tank/sample"]
    assert samples[-1]["u_v"] == 0.0 or samples[-1]["mode"] == "AUTO"
    t = np.array([s["t_s"] for s in samples])
    level = np.array([s["level_pct"] for s in samples])
    for start, end in ((400.0, 600.0), (900.0, 1000.1)):  # at 40 %; after the disturbance
        w = (t >= start) & (t < end)
        assert np.ptp(level[w]) / 2.0 <= 0.5  # no limit cycle
    for end, target in ((600.0, 40.0), (800.0, 50.0)):
        assert abs(level[(t >= end - 5.0) & (t < end)].mean() - target) <= 0.5  # steady
    # Overshoot ≤ 5 % of each step, by `tankctl analyze`'s definitions.
    from tankctl.analysis.steps import analyze
    from tankctl.log.read import read_run

    run_log = read_run(log)
    metrics = analyze(run_log.samples, steps=[(0.0, 40.0), (600.0, 50.0)],
                      disturbances=[(800.0, 10.0)])  # fmt: skip
    assert [st.overshoot_pct <= 5.0 for st in metrics.steps] == [True, True]
    # Settling within T + 6·t_d of the rig's plant (25 s + 36 s), the spec scaled to it.
    settle = [st.settling_time_s for st in metrics.steps]
    assert all(ts is not None and ts <= 25.0 + 6 * 6.0 for ts in settle), settle
    # The log says which plant the gains ran on.
    config = run_log.config or {}
    assert config["rig"]["hardware"]["plant"]["gain"] == 0.85


@pytest.mark.parametrize(
    "plant",
    [
        FopdtPlant(gain=0.7, tau_s=30.0, dead_time_s=9.0),
        FopdtPlant(gain=1.0, tau_s=20.0, dead_time_s=5.0),
    ],
    ids=["slower-longer-delay", "higher-gain-faster"],
)
def test_tuned_gains_hold_on_plants_the_tuner_was_not_given(
    commissioned: dict[str, Path], plant: FopdtPlant
) -> None:
    """Inside the uncertainty box, not one of its corners: no limit cycle, steady ±0.5 %."""
    from tankctl.runtime.lockstep import sim_plan, simulate

    run = simulate(sim_plan(controller="ntsmc", gains=str(commissioned["gains"]),
                            profile="paper", plant=plant))  # fmt: skip
    assert run.result.exit_code == 0 and run.result.trips == 0
    t, level = run.samples["t_s"], run.samples["level_pct"]
    w = (t >= 400.0) & (t < 600.0)
    assert np.ptp(level[w]) / 2.0 <= 0.5
    assert abs(level[(t >= 595.0) & (t < 600.0)].mean() - 40.0) <= 0.5


def test_uncertainty_corners() -> None:
    m = FopdtPlant(gain=0.8, tau_s=20.0, dead_time_s=5.0)
    plants = uncertain_plants("m.yaml", m, PAPER_UNCERTAINTY)
    assert plants[0] == ("m.yaml", m)
    got = {(round(p.gain, 6), round(p.tau_s, 6), round(p.dead_time_s, 6)) for _, p in plants[1:]}
    assert got == {(1.04, 14.0, 10.0), (1.04, 26.0, 3.5), (0.56, 26.0, 3.5), (0.56, 14.0, 10.0)}
    assert plants[1][0] == "m.yaml K+30% T-30% L+100%"


def test_tune_uncertainty_flags(
    commissioned: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = str(commissioned["model"])
    out = tmp_path / "n.yaml"
    # The paper profile: the flags are the point, not a staircase search and its reports.
    code, _, err = run(capsys, "tune", "--plants", model, "--uncertainty", "none", "--budget",
                       "2", "--popsize", "2", "--profile", "paper", "-o", str(out),
                       "--no-progress")  # fmt: skip
    assert code == 0, err
    rec = load_gains(str(out))[0].provenance["ntsmc"]
    assert rec["plants"] == [model] and rec["uncertainty"] == "none"
    for argv, needle in (
        (["--plants", model, "--uncertainty", "lots"], "--uncertainty 'lots'"),
        (["--plants", model, "--uncertainty", "0.3,1.5,-0.3:1"], "need 0 <= K, T < 1"),
        (["--plants", "eq29", "--uncertainty", "paper"], "only with a model file"),
        (["--plants", f"{model},{model}"], "one model file at a time"),
        (["--from-model", "config/profiles/paper.yaml"], "not a model file"),
        (["--from-model", "nope.yaml"], "not found"),
    ):
        code, _, err = run(capsys, "tune", *argv, "--budget", "2", "--no-progress")
        assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, (argv, err)


def test_from_model_writes_every_law(
    commissioned: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "f.yaml"
    code, printed, err = run(capsys, "tune", "--from-model", str(commissioned["model"]), "-o",
                             str(out))  # fmt: skip
    assert code == 0, err
    assert "lambda-tuned PI" in printed and f"wrote {out}" in printed
    gains, _ = load_gains(str(out))
    model, _ = load_model(str(commissioned["model"]))
    assert gains.model == model.model
    assert all(getattr(gains, law) is not None for law in ("ntsmc", "tsmc", "smc", "pid", "smcr"))
    default = load_gains(default_gains_name())[0]
    sigma = gains.provenance["ntsmc"]["sigma"]
    assert sigma == pytest.approx(model.plant.dead_time_s / model_plant(default.model)[1])
    assert gains.ntsmc is not None and default.ntsmc is not None
    assert gains.ntsmc.k == pytest.approx(default.ntsmc.k / sigma**2)
    # No overwrite without --force; a model without dead time has no reduction.
    code, _, err = run(capsys, "tune", "--from-model", str(commissioned["model"]), "-o", str(out))
    assert code == 2 and "file exists" in err
    flat = tmp_path / "flat.yaml"
    flat.write_text(
        "plant: {model: fopdt, gain: 0.6, tau_s: 30, dead_time_s: 0}\n"
        "model: {a: 0.1, b: 0.01, c: 0.01}\n"
    )
    code, _, err = run(capsys, "tune", "--from-model", str(flat), "-o", str(tmp_path / "x.yaml"))
    assert code == 2 and "dead_time_s must be a finite number > 0" in err
    assert not (tmp_path / "x.yaml").exists()
