"""Commissioning a √h tank with a dead zone from its staircase, as a user types it:
identify --run → tune --from-model → run a setpoint staircase, each step judged from
the log against the specification (overshoot ≤ 5 %, settling ≤ T + 6·t_d of the
step's local model plus the ramp's travel, steady ±0.5 %, no limit cycle over ±0.5 %).

The staircase's model file sets the reference model's offset u₀ (the line through the
middle step's steady points), so the feedforward is right from the first step: on
hardware/sim-real.yaml the 25 → 35 % step overshoots 1.2 % with it, 43.6 % without
(docs/commissioning.md)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from mcap_check import read_validated

from tankctl.analysis.model_file import load_model
from tankctl.batch.stairs import (
    CYCLE_PCT,
    OVERSHOOT_PCT,
    STEADY_PCT,
    SpecRow,
    rows_from_run,
    step_limits,
)
from tankctl.cli import main as cli
from tankctl.config import load_gains
from tankctl.log.read import read_run

STEPS = ((0.0, 25.0), (400.0, 35.0), (800.0, 55.0), (1200.0, 70.0))
PROFILE = "name: stairs\nduration_s: 1600\nsetpoints:\n" + "".join(
    f"  - {{t_s: {t:g}, pct: {p:g}}}\n" for t, p in STEPS
)


@pytest.fixture(scope="module")
def staircase_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("stairs")
    model = tmp / "m.yaml"
    assert cli.main(["identify", "--run", "--rig", "sim-real", "--seed", "1",
                     "--log", str(tmp / "stairs.mcap"), "-o", str(model)]) == 0  # fmt: skip
    return model


@pytest.fixture(scope="module")
def formula_run(
    staircase_model: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, list[SpecRow]]:
    """``tune --from-model`` on the staircase's model file, then the setpoint staircase
    25 → 35 → 55 → 70 % on sim-real (lock-step), each step judged from the log against
    the specification (tankctl/batch/stairs.py: the local model of the per-point table,
    sim-real's 0.5 V/s ramp)."""
    import os
    import sys

    tmp = tmp_path_factory.mktemp("formula")
    model, gains = staircase_model, tmp / "g.yaml"
    assert cli.main(["tune", "--from-model", str(model), "-o", str(gains)]) == 0
    profile, log = tmp / "stairs.yaml", tmp / "run.mcap"
    profile.write_text(PROFILE)
    root = Path(__file__).resolve().parent.parent
    env = {**os.environ, "TANKCTL_HOME": str(root)}
    env.pop("TANKCTL_RIG", None)
    out = subprocess.run(
        [sys.executable, "-m", "tankctl", "run", "--rig", "sim-real", "--controller", "ntsmc",
         "--gains", str(gains), "--profile", str(profile), "--speed", "max", "--no-console",
         "--log", str(log)],
        capture_output=True, text=True, env=env, timeout=120, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    read_validated(log)  # the standard reader too
    mf, _ = load_model(str(model))
    limits = step_limits(mf, list(STEPS), ramp_v_per_s=0.5)
    return gains, rows_from_run(read_run(log).samples, limits, 1600.0)


def test_from_model_sets_the_reference_offset(staircase_model: Path, formula_run: tuple) -> None:  # type: ignore[type-arg]
    mf, _ = load_model(str(staircase_model))
    assert mf.chosen == "sqrt-dead-zone"
    p = mf.points[len(mf.points) // 2]
    assert mf.reference_offset_v == pytest.approx(p.u1_v - p.y1_v / p.gain, abs=1e-5)
    assert 1.0 < mf.reference_offset_v < 3.0  # above the 0.8 V dead zone: the √h curvature
    g, _ = load_gains(str(formula_run[0]))
    assert g.ntsmc is not None and g.ntsmc.reference_offset_v == mf.reference_offset_v
    assert g.provenance["ntsmc"]["reference_offset_v"] == pytest.approx(mf.reference_offset_v)


def test_from_model_meets_overshoot_steady_and_no_cycle_at_every_step(
    formula_run: tuple,  # type: ignore[type-arg]
) -> None:
    rows: list[SpecRow] = formula_run[1]
    assert len(rows) == 4
    for r in rows:
        assert r.overshoot_pct <= OVERSHOOT_PCT, r
        assert r.steady_pct <= STEADY_PCT, r
        assert r.cycle_pct <= CYCLE_PCT, r  # half peak-to-peak, last 200 s, raw level


def test_from_model_settles_within_t_plus_six_dead_times_on_the_first_three_steps(
    formula_run: tuple,  # type: ignore[type-arg]
) -> None:
    rows: list[SpecRow] = formula_run[1]
    for r in rows[:3]:
        assert r.settle_s <= r.limit.settle_limit_s, r
        assert r.met


@pytest.mark.xfail(
    strict=True,
    reason="55 → 70 %: 141 s against T + 6·t_d + ramp = 89 s (docs/commissioning.md)",
)
def test_from_model_settles_within_its_limit_on_the_70_pct_step(
    formula_run: tuple,  # type: ignore[type-arg]
) -> None:
    last: SpecRow = formula_run[1][3]
    assert last.settle_s <= last.limit.settle_limit_s


def test_tune_plants_adds_the_sqrt_tank_with_its_dead_zone(staircase_model: Path) -> None:
    """``tune --plants m.yaml`` on a √h model file: the tank itself (``as_sim``) beside
    the local FOPDT and its corners, simulated with its own drive (the search itself is
    measured in docs/commissioning.md: 66 s for a budget of 100)."""
    import argparse
    import dataclasses

    from tankctl.batch.commissioning import around_models
    from tankctl.batch.plantset import parse_weighted_plants
    from tankctl.batch.tune import Study
    from tankctl.config import load_profile, load_rig

    args = argparse.Namespace(uncertainty=None, gains=None, output=None, rig="sim")
    weighted, around = around_models(parse_weighted_plants(str(staircase_model)), args)
    assert around is not None and around.actuators is not None
    names = [n for n, _, _ in weighted]
    assert len(names) == 6 and names[-1].endswith("sqrt(h) tank")
    assert len(around.actuators) == 6
    assert around.actuators[-1].dead_zone_v == pytest.approx(0.8, abs=0.15)
    # The local FOPDT and its corners behind the reference model's offset u₀: the line
    # y = K·(u − u₀) through the middle step, as the law's feedforward has it.
    u0 = around.model.reference_offset_v
    assert all(a is not None and a.dead_zone_v == u0 for a in around.actuators[:-1])
    rig, _ = load_rig("sim")
    # The paper's first 200 s: the first step's rise is where a dead zone shows.
    profile = dataclasses.replace(load_profile("paper")[0], duration_s=200.0)
    tank = [(names[-1], weighted[-1][1])]

    def steps(actuators: list | None) -> dict:  # type: ignore[type-arg]
        study = Study("ntsmc", around.base, tank, [1], rig, profile, actuators=actuators)
        return study.evaluate([around.base])[1]

    with_zone, without = steps([around.actuators[-1]]), steps(None)
    # The same tank without its dead zone is another plant: the drive reaches the runs.
    assert with_zone["iae_target"][0, 0, 0] != pytest.approx(without["iae_target"][0, 0, 0])
