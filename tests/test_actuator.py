"""The virtual tank's pump drive (dead zone, VFD ramp) and hand-valve changes: the scalar
and array forms agree, and the batch simulator agrees with the lock-step runtime."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest

from tankctl.batch import BatchResult, simulate_batch
from tankctl.batch.plants import BatchPlants
from tankctl.config import (
    ActuatorSim,
    FopdtPlant,
    LoadStep,
    Plant,
    Profile,
    RigConfig,
    SecondOrderPlant,
    SetpointChange,
    SimHardware,
    TorricelliPlant,
    ValveChange,
    load_gains,
    load_rig,
    typedload,
)
from tankctl.core.errors import ConfigError
from tankctl.hal.sim.actuator import Actuator, ActuatorArray, effective_v
from tankctl.hal.sim.plants import outflow_factor_at
from tankctl.runtime.lockstep import sim_plan, simulate

REAL = load_rig("sim-real")[0]
SIM = load_rig("sim")[0]
TOL = 1e-9


def _rig(base: RigConfig, **actuator: float) -> RigConfig:
    hw = base.hardware
    assert isinstance(hw, SimHardware)
    drive = dataclasses.replace(hw.actuator, **actuator)
    return dataclasses.replace(base, hardware=dataclasses.replace(hw, actuator=drive))


def test_sim_real_rig_has_the_real_pump_and_sim_has_none() -> None:
    hw = REAL.hardware
    assert isinstance(hw, SimHardware)
    assert hw.plant.model == "torricelli"
    assert (hw.actuator.dead_zone_v, hw.actuator.ramp_v_per_s) == (0.8, 0.5)
    assert hw.sensor.noise_rms_v == 0.005
    sim = SIM.hardware
    assert isinstance(sim, SimHardware) and sim.actuator.is_ideal


def test_dead_zone_keeps_the_full_scale() -> None:
    assert effective_v(0.79, 0.8, 5.0) == 0.0
    assert effective_v(0.8, 0.8, 5.0) == 0.0
    assert effective_v(5.0, 0.8, 5.0) == pytest.approx(5.0, abs=1e-15)
    assert effective_v(2.9, 0.8, 5.0) == pytest.approx(5.0 * 2.1 / 4.2)
    assert effective_v(1.7, 0.0, 5.0) == 1.7


def test_ramp_slews_the_applied_voltage() -> None:
    drive = Actuator(ActuatorSim(ramp_v_per_s=0.5), 0.1)
    applied = [drive.step(5.0) for _ in range(12)]
    assert applied[9] == pytest.approx(0.5)  # 1 s at 0.5 V/s
    down = Actuator(ActuatorSim(ramp_v_per_s=0.5), 0.1)
    down.applied_v = 1.0
    assert down.step(0.97) == 0.97  # within one step: reaches the command
    assert down.step(0.0) == pytest.approx(0.92)


def test_scalar_and_array_drives_agree() -> None:
    cfgs = [
        ActuatorSim(),
        ActuatorSim(dead_zone_v=0.8),
        ActuatorSim(ramp_v_per_s=0.25),
        ActuatorSim(dead_zone_v=1.0, ramp_v_per_s=0.5),
    ]
    rng = np.random.default_rng(3)
    commands = np.repeat(rng.uniform(0.0, 5.0, 40), 25)
    scalar = [Actuator(c, 0.1) for c in cfgs]
    array = ActuatorArray(cfgs, 0.1)
    for u in commands:
        got = array.step(np.full(len(cfgs), u))
        want = [d.step(float(u)) for d in scalar]
        assert np.max(np.abs(got - np.array(want))) <= 1e-12


def test_valve_schedule_holds_the_last_change() -> None:
    valves = [(100.0, 1.2), (300.0, 0.9)]
    assert outflow_factor_at(valves, 99.9) == 1.0
    assert outflow_factor_at(valves, 100.0) == 1.2
    assert outflow_factor_at(valves, 299.0) == 1.2
    assert outflow_factor_at(valves, 1e6) == 0.9


def test_profile_valves_are_checked() -> None:
    with pytest.raises(ConfigError, match="time order"):
        typedload.load(Profile, {"valves": [{"t_s": 10, "outflow_factor": 1.2}, {"t_s": 5}]})
    with pytest.raises(ConfigError, match="outflow_factor"):
        typedload.load(Profile, {"valves": [{"t_s": 10, "outflow_factor": 0.0}]})
    with pytest.raises(ConfigError, match="dead_zone_v"):
        typedload.load(ActuatorSim, {"dead_zone_v": 5.0})


@pytest.mark.parametrize(
    ("plant", "settled"),
    [
        # FOPDT: y = K·u/f. Torricelli: k_valve·f·√h = q, so h falls by f².
        (FopdtPlant(), lambda y0: y0 / 1.25),
        (TorricelliPlant(), lambda y0: y0 / 1.25**2),
    ],
)
def test_a_valve_change_moves_the_open_loop_level(
    plant: Plant, settled: Callable[[float], float]
) -> None:
    # 300 s each side of the change: both levels are then within 2e-4 of their steady
    # state (the tank's time constant near 3 V is ~25 s), ten times inside the tolerance.
    plants = BatchPlants([plant], 0.1)
    for _ in range(3000):
        plants.step(np.array([3.0]))
    y0 = float(plants.level_v[0])
    plants.set_outflow_factor(1.25)
    for _ in range(3000):
        plants.step(np.array([3.0]))
    assert float(plants.level_v[0]) == pytest.approx(settled(y0), rel=2e-3)


LOADED = Profile(
    name="real",
    duration_s=500.0,
    setpoints=(SetpointChange(0.0, 30.0), SetpointChange(200.0, 45.0), SetpointChange(380, 35)),
    loads=(LoadStep(150.0, 30.0, -0.4),),
    valves=(ValveChange(120.0, 1.2), ValveChange(330.0, 0.9)),
)
PLANTS: list[Plant] = [FopdtPlant(), TorricelliPlant(), SecondOrderPlant()]


DEFAULT = load_gains("default")[0]  # parsed once (~0.1 s a file); GainSet is frozen
REAL_DRIVE = REAL.hardware.actuator if isinstance(REAL.hardware, SimHardware) else None
DRIVES: list[dict[str, float]] = [{}, {"ramp_v_per_s": 0.25, "dead_zone_v": 1.0}]


def _row(batch: BatchResult, plant: int, seed: int = 0) -> int:
    """The run of (plant, seed) by their indices in a one-gain-set batch's arguments."""
    n_plants, n_gains, n_seeds = batch.shape
    assert n_gains == 1 and plant < n_plants and seed < n_seeds
    i = plant * n_seeds + seed
    assert batch.plant_index[i] == plant
    return i


@pytest.fixture(scope="module")
def ideal() -> BatchResult:
    """The sim rig's ideal drive (skipped: no array code), NTSMC on the FOPDT and the
    Torricelli tank, seed 1: shared by the last two tests (batch runs are independent
    row by row)."""
    return simulate_batch("ntsmc", [DEFAULT], PLANTS[:2], rig=SIM, profile=LOADED)


@pytest.fixture(scope="module")
def real_pump() -> dict[str, BatchResult]:
    """Per law, one batch on sim-real: plants 0-2 with the rig's own drive, 3-5 with
    DRIVES[1] and 6-8 with an ideal drive, given per plant (actuators=, the rig's drive
    replaced; test_per_plant_actuators_replace_the_rigs shows that equals a rig with
    that drive)."""
    assert REAL_DRIVE is not None
    drives = (
        [REAL_DRIVE] * len(PLANTS)
        + [dataclasses.replace(REAL_DRIVE, **DRIVES[1])] * len(PLANTS)
        + [ActuatorSim()] * len(PLANTS)
    )
    return {
        law: simulate_batch(
            law, [DEFAULT], PLANTS * 3, [2], rig=REAL, profile=LOADED, actuators=drives
        )
        for law in ("ntsmc", "pid")
    }


@pytest.mark.parametrize("law", ["ntsmc", "pid"])
@pytest.mark.parametrize("drive", DRIVES)
def test_batch_equals_scalar_with_the_real_pump_and_valves(
    law: str, drive: dict[str, float], real_pump: dict[str, BatchResult]
) -> None:
    rig = _rig(REAL, **drive)
    batch = real_pump[law]
    first = DRIVES.index(drive) * len(PLANTS)  # this drive's block of plants in the batch
    rows = [_row(batch, first + p) for p in range(len(PLANTS))]
    for i, plant in zip(rows, PLANTS, strict=True):
        run = simulate(
            sim_plan(controller=law, gains=DEFAULT, rig=rig, profile=LOADED, plant=plant, seed=2)
        )
        for col in ("u_v", "level_v"):
            worst = float(np.max(np.abs(batch[col][i] - run.samples[col])))
            assert worst <= TOL, f"{plant.model} {col}: {worst:.3g}"
    # The drive changes the run (the batch does not ignore it): the same rig, plants,
    # valves and noise with an ideal drive give other levels.
    plain = [_row(batch, 2 * len(PLANTS) + p) for p in range(len(PLANTS))]
    assert not np.allclose(batch["level_v"][plain], batch["level_v"][rows])


PER_PLANT_DRIVES = [
    ActuatorSim(),
    ActuatorSim(dead_zone_v=0.8, ramp_v_per_s=0.5),
    ActuatorSim(ramp_v_per_s=1e4),  # never binds: see the last test
    ActuatorSim(ramp_v_per_s=1e4),
]
PER_PLANT: list[Plant] = [TorricelliPlant(), TorricelliPlant(), FopdtPlant(), TorricelliPlant()]


@pytest.fixture(scope="module")
def per_plant() -> BatchResult:
    """NTSMC on the sim rig with a drive given per plant (PER_PLANT_DRIVES), one batch
    for the last two tests."""
    return simulate_batch(
        "ntsmc", [DEFAULT], PER_PLANT, rig=SIM, profile=LOADED, actuators=PER_PLANT_DRIVES
    )


def test_per_plant_actuators_replace_the_rigs(ideal: BatchResult, per_plant: BatchResult) -> None:
    # The Torricelli tank alone on the sim rig, seed 1: a row of the shared ideal batch.
    alone = ideal["u_v"][_row(ideal, PLANTS.index(TorricelliPlant()))]
    real_rig = _rig(SIM, **vars_of(PER_PLANT_DRIVES[1]))
    real = simulate_batch("ntsmc", [DEFAULT], [TorricelliPlant()], rig=real_rig, profile=LOADED)
    assert np.array_equal(per_plant["u_v"][0], alone)
    assert np.array_equal(per_plant["u_v"][1], real["u_v"][0])


def vars_of(cfg: ActuatorSim) -> dict[str, float]:
    return {"dead_zone_v": cfg.dead_zone_v, "ramp_v_per_s": cfg.ramp_v_per_s}


def test_an_ideal_drive_leaves_the_paper_plant_bit_for_bit(
    ideal: BatchResult, per_plant: BatchResult
) -> None:
    # A drive whose ramp never binds and with no dead zone goes through the array code
    # (not skipped) and must give the command itself: sim.yaml's figures cannot move.
    # The fast drive is given per plant (rows 2-3 of per_plant; the previous test shows a
    # drive given so equals a rig with that drive); the ideal batch skips the drive.
    plants: list[Plant] = [FopdtPlant(), TorricelliPlant()]
    a = [_row(ideal, PLANTS.index(p)) for p in plants]
    b = [_row(per_plant, 2 + k) for k in range(len(plants))]
    assert [PER_PLANT[i] for i in b] == plants
    for col in ("u_v", "level_v"):
        assert np.array_equal(ideal[col][a], per_plant[col][b])
