"""tankctl study robustness: the 44-plant grid, the judging rules, and one plant's
figures checked against the scalar runtime and an independent computation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tankctl.batch.commissioning import default_gains_name
from tankctl.cli import main as cli
from tankctl.config import FopdtPlant, TorricelliPlant, load_gains, load_profile, load_rig
from tankctl.experiments.robustness import grid, reach_v, run_study


def test_the_grid() -> None:
    plants = grid()
    assert len(plants) == 44 and len({p.key for p in plants}) == 44
    fopdt = [p for p in plants if isinstance(p.plant, FopdtPlant)]
    tanks = [p for p in plants if isinstance(p.plant, TorricelliPlant)]
    assert len(fopdt) == 36 and len(tanks) == 8
    assert {(p.plant.gain, p.plant.tau_s, p.plant.dead_time_s) for p in fopdt} == {
        (k, t, d) for k in (0.45, 0.64, 0.85) for t in (25.0, 35.0, 50.0) for d in (2, 4, 6, 8)
    }
    assert all(p.plant.step_v == 3.5 for p in tanks)  # type: ignore[union-attr]
    # K·5 V: 2.25 V = 45 % on the weak FOPDT, more than 50 % on the √h tank of K 0.45
    # (its gain rises with level: calibrated at the 3.5 V step).
    assert reach_v(FopdtPlant(gain=0.45), 5.0) == pytest.approx(2.25)
    weak_tank = next(p for p in tanks if p.key == "sqrt-h K0.45 T35 L4")
    assert reach_v(weak_tank.plant, 5.0) > 2.5
    assert reach_v(weak_tank.plant, 3.5) == pytest.approx(0.45 * 3.5)


def test_study_judges_one_plant_as_the_runtime_does() -> None:
    """A small grid through run_study; the √h tank with 8 s dead time re-run on the scalar
    lock-step runtime gives the same limit-cycle amplitude and overshoot."""
    from tankctl.analysis.steps import analyze
    from tankctl.runtime.lockstep import sim_plan, simulate

    default = load_gains(default_gains_name())[0]
    chosen = [p for p in grid() if p.key in ("sqrt-h K0.64 T35 L8", "fopdt K0.45 T25 L2")]
    study = run_study(default, rig=load_rig("sim")[0], profile=load_profile("paper")[0],
                      plants=chosen)  # fmt: skip
    ntsmc, _, lam = study.summaries
    assert [s.label for s in study.summaries] == [f"NTSMC {default.name}", "SIMC PI",
                                                  "λ-PI (λ = 3θ)"]  # fmt: skip
    weak = next(p for p in ntsmc.plants if p.plant == "fopdt K0.45 T25 L2")
    assert weak.steps_judged == 1 and len(weak.overshoot_pct) == 1  # cannot reach 50 %
    tank = next(p for p in ntsmc.plants if p.plant == "sqrt-h K0.64 T35 L8")
    assert tank.steps_judged == 2

    plan = sim_plan(controller="ntsmc", gains=default, profile="paper", plant=chosen[1].plant)
    run = simulate(plan)
    t, level = run.samples["t_s"], run.samples["level_pct"]
    pre = (t >= 400.0 - 1e-9) & (t < 600.0 - 1e-9)
    end = t > t[-1] - 100.0 + 1e-9
    amp = max(np.ptp(level[pre]), np.ptp(level[end])) / 2.0
    assert tank.limit_cycle_pct == pytest.approx(amp, abs=1e-6)
    m = analyze(run.samples, steps=plan.setpoints, disturbances=[(800.0, 10.0)],
                options=None)  # fmt: skip
    # The batch's overshoot is on the raw level, analyze's on a 1 s average: close.
    assert tank.overshoot_pct[0] == pytest.approx(m.steps[0].overshoot_pct, abs=1.0)
    summary = ntsmc.summary()
    assert summary["plants"] == 2 and summary["step2"]["judged"] == 1
    assert lam.summary()["limit_cycles"] == 0


def test_study_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["study", "robustness", "--json", "--out", str(tmp_path)]) == 0
    doc = json.loads(capsys.readouterr().out)
    name = default_gains_name()  # the shipped default: the study follows it
    assert [c["controller"] for c in doc["controllers"]] == [
        f"NTSMC {name}", "SIMC PI", "λ-PI (λ = 3θ)"]  # fmt: skip
    for c in doc["controllers"]:
        assert c["plants"] == 44 and len(c["per_plant"]) == 44
        assert c["step1"]["judged"] == 44 and c["step2"]["judged"] == 32  # 12 weak FOPDT
    assert doc["controllers"][2]["limit_cycles"] == 0  # λ = 3θ holds the whole grid
    assert doc["setup"]["default_gains"] == name
    assert (tmp_path / "robustness.json").is_file()
    assert f"| NTSMC {name} |" in (tmp_path / "robustness.md").read_text()


def test_study_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    for argv, needle in (
        (["--laws", "xyz"], "--laws 'xyz'"),
        (["--gains", "paper", "--laws", "pid"], "no pid section"),
        (["--model", "nope"], "no model named 'nope'"),
        # The docs quote the defaults: another option with --write-docs is refused.
        (["--write-docs", "--seed", "2"], "--write-docs: the docs quote the defaults; drop --seed"),
        (["--write-docs", "--profile", "paper-robust"], "drop --profile"),
        (["--write-docs", "--laws", "smc"], "has no table of `tankctl study robustness --laws smc"),
    ):
        assert cli.main(["study", "robustness", *argv]) == 2
        err = capsys.readouterr().err
        assert needle in err and len(err.strip().splitlines()) == 1, err
