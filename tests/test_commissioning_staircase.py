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


def test_identify_from_model_run_meets_overshoot_and_steady_at_every_step(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    model, gains = tmp_path / "m.yaml", tmp_path / "g.yaml"
    assert cli.main(["identify", "--run", "--rig", "sim-real", "--seed", "1",
                     "--log", str(tmp_path / "stairs.mcap"), "-o", str(model)]) == 0  # fmt: skip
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
