"""The reference model's schedule on rigs with a pump dead zone (laws/reference.py):
the batch form agrees with the scalar one, and the learnt line feeds the next step
forward better than the model alone (asserted from the run's samples)."""

from __future__ import annotations

import dataclasses

import numpy as np

from tankctl.batch import simulate_batch
from tankctl.batch.judge import judge
from tankctl.config import (
    FopdtPlant,
    GainSet,
    Plant,
    Profile,
    SetpointChange,
    SimHardware,
    TorricelliPlant,
    ValveChange,
    load_gains,
    load_rig,
)
from tankctl.runtime.lockstep import sim_plan, simulate

REAL = load_rig("sim-real")[0]
STAIRS = Profile(
    name="stairs",
    duration_s=760.0,
    setpoints=(
        SetpointChange(0.0, 25.0),
        SetpointChange(180.0, 35.0),
        SetpointChange(360.0, 55.0),
        SetpointChange(560.0, 35.0),
    ),
    valves=(ValveChange(660.0, 1.1),),
)


def _gains(**changes: float) -> GainSet:
    base = load_gains("default")[0]
    assert base.ntsmc is not None
    return dataclasses.replace(base, ntsmc=dataclasses.replace(base.ntsmc, **changes))


def test_batch_equals_scalar_with_the_schedule_on_a_dead_zone_rig() -> None:
    gains = _gains(reference_offset_v=0.3, reference_gain_range=2.0)
    plants: list[Plant] = [FopdtPlant(), TorricelliPlant()]
    batch = simulate_batch("ntsmc", [gains], plants, [4], rig=REAL, profile=STAIRS)
    for i, plant in enumerate(plants):
        run = simulate(
            sim_plan(controller="ntsmc", gains=gains, rig=REAL, profile=STAIRS, plant=plant, seed=4)
        )
        for col in ("u_v", "level_v"):
            worst = float(np.max(np.abs(batch[col][i] - run.samples[col])))
            assert worst <= 1e-9, f"{plant.model} {col}: {worst:.3g}"


def test_the_learnt_line_feeds_the_third_step_forward() -> None:
    # A linear tank behind a 0.8 V dead zone: after two settled setpoints the schedule's
    # line is the plant's own (slope K·5/4.2, offset 0.8 V); the model alone has neither.
    hw = REAL.hardware
    assert isinstance(hw, SimHardware)
    rig = dataclasses.replace(REAL, hardware=dataclasses.replace(hw, plant=FopdtPlant()))
    fixed, learnt = _gains(reference_gain_range=1.0), _gains(reference_gain_range=2.0)
    batch = simulate_batch("ntsmc", [fixed, learnt], [FopdtPlant()], rig=rig, profile=STAIRS)
    figures = judge(batch)
    # The 35 -> 55 % step (ov2): with the line learnt it stays within the specification.
    assert figures["ov2_pct"][1] <= 5.0
    assert (
        figures["ov2_pct"][1] < figures["ov2_pct"][0] or figures["ts2_s"][1] < figures["ts2_s"][0]
    )
