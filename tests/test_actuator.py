"""The virtual tank's pump drive (dead zone, VFD ramp) and hand-valve changes: the scalar
and array forms agree, and the batch simulator agrees with the lock-step runtime."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest

from tankctl.batch import simulate_batch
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
    plants = BatchPlants([plant], 0.1)
    for _ in range(4500):
        plants.step(np.array([3.0]))
    y0 = float(plants.level_v[0])
    plants.set_outflow_factor(1.25)
    for _ in range(6000):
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


@pytest.mark.parametrize("law", ["ntsmc", "pid"])
@pytest.mark.parametrize("drive", [{}, {"ramp_v_per_s": 0.25, "dead_zone_v": 1.0}])
def test_batch_equals_scalar_with_the_real_pump_and_valves(
    law: str, drive: dict[str, float]
) -> None:
    rig = _rig(REAL, **drive)
    gains = load_gains("default")[0]
    batch = simulate_batch(
        law, [gains], PLANTS, [2], rig=rig, profile=LOADED, record=("u_v", "level_v")
    )
    for i, plant in enumerate(PLANTS):
        run = simulate(
            sim_plan(controller=law, gains=gains, rig=rig, profile=LOADED, plant=plant, seed=2)
        )
        for col in ("u_v", "level_v"):
            worst = float(np.max(np.abs(batch[col][i] - run.samples[col])))
            assert worst <= TOL, f"{plant.model} {col}: {worst:.3g}"
    # The drive and the valves change the run (neither side ignores them).
    ideal = simulate_batch(law, [gains], PLANTS, [2], rig=SIM, profile=LOADED)
    assert not np.allclose(ideal["level_v"], batch["level_v"])


def test_per_plant_actuators_replace_the_rigs() -> None:
    gains = load_gains("default")[0]
    drives = [ActuatorSim(), ActuatorSim(dead_zone_v=0.8, ramp_v_per_s=0.5)]
    plants: list[Plant] = [TorricelliPlant(), TorricelliPlant()]
    batch = simulate_batch("ntsmc", [gains], plants, rig=SIM, profile=LOADED, actuators=drives)
    alone = simulate_batch("ntsmc", [gains], plants[:1], rig=SIM, profile=LOADED)
    real_rig = _rig(SIM, **vars_of(drives[1]))
    real = simulate_batch("ntsmc", [gains], plants[:1], rig=real_rig, profile=LOADED)
    assert np.array_equal(batch["u_v"][0], alone["u_v"][0])
    assert np.array_equal(batch["u_v"][1], real["u_v"][0])


def vars_of(cfg: ActuatorSim) -> dict[str, float]:
    return {"dead_zone_v": cfg.dead_zone_v, "ramp_v_per_s": cfg.ramp_v_per_s}


def test_an_ideal_drive_leaves_the_paper_plant_bit_for_bit() -> None:
    # A drive whose ramp never binds and with no dead zone goes through the array code
    # (not skipped) and must give the command itself: sim.yaml's figures cannot move.
    gains = load_gains("default")[0]
    fast = _rig(SIM, ramp_v_per_s=1e4)
    plants: list[Plant] = [FopdtPlant(), TorricelliPlant()]
    a = simulate_batch("ntsmc", [gains], plants, rig=SIM, profile=LOADED)
    b = simulate_batch("ntsmc", [gains], plants, rig=fast, profile=LOADED)
    assert np.array_equal(a["u_v"], b["u_v"]) and np.array_equal(a["level_v"], b["level_v"])
