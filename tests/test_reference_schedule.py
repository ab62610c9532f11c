"""The reference model's schedule on rigs with a pump dead zone (laws/reference.py):
the batch form agrees with the scalar one, and the learnt line feeds the next step
forward better than the model alone (asserted from the run's samples)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tankctl.batch import BatchResult, simulate_batch
from tankctl.batch.judge import judge
from tankctl.config import (
    FopdtPlant,
    GainSet,
    Plant,
    Profile,
    SetpointChange,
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


SCHEDULED = _gains(reference_offset_v=0.3, reference_gain_range=2.0)
FIXED, LEARNT = _gains(reference_gain_range=1.0), _gains(reference_gain_range=2.0)
PLANTS: list[Plant] = [FopdtPlant(), TorricelliPlant()]
SEEDS = [4, 1]


@pytest.fixture(scope="module")
def stairs() -> BatchResult:
    """Both tests' runs in one batch (its cost is per cycle, not per run): gain sets
    SCHEDULED, FIXED, LEARNT × PLANTS × SEEDS on sim-real. The batch takes its plants
    from its arguments, not from the rig, so one rig serves both tests."""
    return simulate_batch(
        "ntsmc", [SCHEDULED, FIXED, LEARNT], PLANTS, SEEDS, rig=REAL, profile=STAIRS
    )


def _row(batch: BatchResult, plant: int, gain: int, seed: int) -> int:
    _, n_gains, n_seeds = batch.shape
    i = (plant * n_gains + gain) * n_seeds + seed
    assert (batch.plant_index[i], batch.gain_index[i], batch.seed[i]) == (
        plant,
        gain,
        SEEDS[seed],
    )
    return i


def test_batch_equals_scalar_with_the_schedule_on_a_dead_zone_rig(stairs: BatchResult) -> None:
    for p, plant in enumerate(PLANTS):
        run = simulate(
            sim_plan(
                controller="ntsmc", gains=SCHEDULED, rig=REAL, profile=STAIRS, plant=plant, seed=4
            )
        )
        i = _row(stairs, p, 0, SEEDS.index(4))
        for col in ("u_v", "level_v"):
            worst = float(np.max(np.abs(stairs[col][i] - run.samples[col])))
            assert worst <= 1e-9, f"{plant.model} {col}: {worst:.3g}"


def test_the_learnt_line_feeds_the_third_step_forward(stairs: BatchResult) -> None:
    # A linear tank behind a 0.8 V dead zone: after two settled setpoints the schedule's
    # line is the plant's own (slope K·5/4.2, offset 0.8 V); the model alone has neither.
    # The runs: FIXED and LEARNT on the FOPDT plant, seed 1.
    fixed, learnt = (_row(stairs, PLANTS.index(FopdtPlant()), g, SEEDS.index(1)) for g in (1, 2))
    figures = judge(stairs)
    ov2, ts2 = figures["ov2_pct"], figures["ts2_s"]
    # The 35 -> 55 % step (ov2): with the line learnt it stays within the specification.
    assert ov2[learnt] <= 5.0
    assert ov2[learnt] < ov2[fixed] or ts2[learnt] < ts2[fixed]
