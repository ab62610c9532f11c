"""Experiment profiles and model files as the issue describes them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tankctl.analysis.model_file import load_model
from tankctl.config import FopdtPlant, available, load_profile
from tankctl.core.errors import ConfigError
from tankctl.runtime.lockstep import sim_plan, simulate
from tankctl.runtime.plan import plan_run


@pytest.mark.parametrize("name", ["paper", "paper-robust", "paper-ramp"])
def test_the_paper_protocol(name: str) -> None:
    prof, _ = load_profile(name)
    assert prof.duration_s == 1000
    assert [(s.t_s, s.pct) for s in prof.setpoints] == [(0, 40), (600, 50)]
    assert [(d.t_s, d.duration_s, d.level_pct) for d in prof.disturbances] == [(800, 10, 1.2)]


def test_the_robust_profile_runs_on_the_eq31_plant() -> None:
    prof, _ = load_profile("paper-robust")
    assert prof.plant == FopdtPlant(gain=0.832, tau_s=45.5, dead_time_s=2.8)
    assert load_profile("paper")[0].plant is None  # the rig's plant: Eq 29


def test_a_profile_ramps_its_setpoint_changes(tmp_path: Path) -> None:
    plan = plan_run(profile="paper-ramp", speed="max", log=str(tmp_path / "x.mcap"))
    assert plan.run.setpoint_ramp_pct_per_s == 0.1 and plan.run.setpoint_filter_tau_s == 0.0
    sim = simulate(sim_plan(controller="ntsmc", profile="paper-ramp", duration_s=700.0))
    t, sp = sim.samples["t_s"], sim.samples["setpoint_pct"]
    # r leaves the measured level at 0.1 %/s: 20 % after 200 s, 45 % 50 s after 600 s.
    assert sp[np.searchsorted(t, 200.0)] == pytest.approx(20.0, abs=0.2)
    assert sp[np.searchsorted(t, 650.0)] == pytest.approx(45.0, abs=0.3)


def test_a_profile_cannot_both_ramp_and_filter(tmp_path: Path) -> None:
    bad = tmp_path / "both.yaml"
    bad.write_text("setpoint_ramp_pct_per_s: 0.1\nsetpoint_filter_tau_s: 5\n")
    with pytest.raises(ConfigError, match="choose either"):
        load_profile(str(bad))


@pytest.mark.parametrize("name", available("config/models"))
def test_shipped_model_files_load(name: str) -> None:
    model, _ = load_model(name)
    assert model.plant.gain > 0 and model.model.c > 0


def test_the_eq31_model_file_is_the_papers_eq32() -> None:
    model, _ = load_model("eq31")
    assert (model.model.a, model.model.b, model.model.c) == pytest.approx(
        (0.379, 0.00785, 0.00653), rel=2e-3
    )
