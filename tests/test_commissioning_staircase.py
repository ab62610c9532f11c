"""Commissioning a √h tank with a dead zone from its staircase, as a user types it:
identify --run → tune --from-model → run a setpoint staircase, judged from the log.

The staircase's model file sets the reference model's offset u₀ (the line through the
middle step's steady points), so the feedforward is right from the first step: on
hardware/sim-real.yaml the 25 → 35 % step overshoots 1.2 % with it, 43.6 % without
(docs/commissioning.md)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from mcap_check import read_validated

from tankctl.analysis.model_file import load_model
from tankctl.analysis.steps import analyze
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


def test_identify_from_model_run_meets_overshoot_and_steady_at_every_step(
    staircase_model: Path,
    tmp_path: Path,
    tankctl_cmd: list[str],
    subprocess_env: dict[str, str],
) -> None:
    model, gains = staircase_model, tmp_path / "g.yaml"
    mf, _ = load_model(str(model))
    assert mf.chosen == "sqrt-dead-zone"
    p = mf.points[len(mf.points) // 2]
    assert mf.reference_offset_v == pytest.approx(p.u1_v - p.y1_v / p.gain, abs=1e-5)
    assert 1.0 < mf.reference_offset_v < 3.0  # above the 0.8 V dead zone: the √h curvature
    assert cli.main(["tune", "--from-model", str(model), "-o", str(gains)]) == 0
    g, _ = load_gains(str(gains))
    assert g.ntsmc is not None and g.ntsmc.reference_offset_v == mf.reference_offset_v
    assert g.provenance["ntsmc"]["reference_offset_v"] == pytest.approx(mf.reference_offset_v)

    profile, log = tmp_path / "stairs.yaml", tmp_path / "run.mcap"
    profile.write_text(PROFILE)
    out = subprocess.run(
        [*tankctl_cmd, "run", "--rig", "sim-real", "--controller", "ntsmc", "--gains",
         str(gains), "--profile", str(profile), "--speed", "max", "--no-console",
         "--log", str(log)],
        capture_output=True, text=True, env=subprocess_env, timeout=120, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    samples = read_validated(log)["/tank/sample"]
    t = np.array([s["t_s"] for s in samples])
    level = np.array([s["level_pct"] for s in samples])
    ends = [t_s for t_s, _ in STEPS[1:]] + [1600.0]
    for (_, target), end in zip(STEPS, ends, strict=True):
        last = level[(t >= end - 50.0) & (t < end)]
        assert abs(last.mean() - target) <= 0.5  # steady
        assert np.ptp(last) / 2.0 <= 0.5  # no limit cycle
    metrics = analyze(read_run(log).samples, steps=list(STEPS), disturbances=[])
    overshoot = [st.overshoot_pct for st in metrics.steps]
    assert all(o <= 5.0 for o in overshoot), overshoot


def test_tune_plants_adds_the_sqrt_tank_with_its_dead_zone(staircase_model: Path) -> None:
    """``tune --plants m.yaml`` on a √h model file: the tank itself (``as_sim``) beside
    the local FOPDT and its corners, simulated with its own drive (the search itself is
    measured in docs/commissioning.md: 66 s for a budget of 100)."""
    import argparse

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
    assert all(a is not None and a.dead_zone_v == 0.0 for a in around.actuators[:-1])
    rig, _ = load_rig("sim")
    profile, _ = load_profile("paper")
    tank = [(names[-1], weighted[-1][1])]

    def steps(actuators: list | None) -> dict:  # type: ignore[type-arg]
        study = Study("ntsmc", around.base, tank, [1], rig, profile, actuators=actuators)
        return study.evaluate([around.base])[1]

    with_zone, without = steps([around.actuators[-1]]), steps(None)
    # The same tank without its dead zone is another plant: the drive reaches the runs.
    assert with_zone["iae_target"][0, 0, 0] != pytest.approx(without["iae_target"][0, 0, 0])
