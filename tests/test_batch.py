"""The batch simulator against the scalar runtime (``tankctl.runtime.lockstep``), per law."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tankctl.batch import BatchResult, simulate_batch
from tankctl.batch.metrics import compute
from tankctl.config import (
    LAWS,
    Disturbance,
    FopdtPlant,
    GainSet,
    LoadStep,
    PidGains,
    Plant,
    PredictorModel,
    Profile,
    RunConfig,
    SecondOrderPlant,
    SetpointChange,
    TorricelliPlant,
    load_gains,
    load_profile,
    load_rig,
    typedload,
)
from tankctl.runtime.lockstep import sim_plan, simulate

RIG = load_rig("sim")[0]
PAPER = load_profile("paper")[0]
EQ31 = FopdtPlant(gain=0.832, tau_s=45.5, dead_time_s=2.8)
PLANTS: list[Plant] = [RIG.hardware.plant, EQ31, TorricelliPlant(), SecondOrderPlant()]
# The paper protocol compressed to 300 s (step, second step, disturbance) keeps the
# per-law comparisons cheap; the full protocol runs for NTSMC and the paper gains.
SHORT = Profile(
    name="short",
    duration_s=300.0,
    setpoints=(SetpointChange(0.0, 40.0), SetpointChange(150.0, 50.0)),
    disturbances=(Disturbance(220.0, 10.0, 1.2),),
)
TOL = 1e-9


def assert_same(batch: BatchResult, i: int, scalar: dict[str, np.ndarray]) -> None:
    for col in ("u_v", "level_v", "s", "u_unclamped_v"):
        a, b = batch[col][i], scalar[col]
        assert a.shape == b.shape
        assert np.array_equal(np.isnan(a), np.isnan(b)), col
        ok = ~np.isnan(a)
        worst = float(np.max(np.abs(a[ok] - b[ok]), initial=0.0))
        assert worst <= TOL, f"{col}: batch and scalar differ by {worst:.3g}"


ALL = ("u_v", "level_v", "s", "u_unclamped_v")


def row(batch: BatchResult, plant: int, gain: int = 0, seed: int = 0) -> int:
    """The run of (plant, gain set, seed) by their indices in the batch's arguments."""
    n_plants, n_gains, n_seeds = batch.shape
    assert plant < n_plants and gain < n_gains and seed < n_seeds
    i = (plant * n_gains + gain) * n_seeds + seed
    assert (batch.plant_index[i], batch.gain_index[i]) == (plant, gain)
    return i


# Gain files are parsed once per module (~0.1 s each); GainSet is frozen.
TUNED = load_gains("tuned")[0]
PAPER_GAINS = load_gains("paper")[0]
SEEDS = [1, 7]


@pytest.fixture(scope="module")
def ntsmc_paper() -> BatchResult:
    """NTSMC on the full paper protocol: the tuned gains on every plant and both seeds,
    and the paper gains (the limit cycle) on the rig's plant, in one batch: its cost is
    per cycle, nearly the same for 16 runs as for one."""
    return simulate_batch(
        "ntsmc", [TUNED, PAPER_GAINS], PLANTS, SEEDS, rig=RIG, profile=PAPER, record=ALL
    )


@pytest.mark.parametrize("law", LAWS)
def test_batch_equals_scalar_runtime_for_every_plant_and_seed(
    law: str, request: pytest.FixtureRequest
) -> None:
    if law == "ntsmc":
        batch, seeds, profile = request.getfixturevalue("ntsmc_paper"), SEEDS, PAPER
    else:
        seeds, profile = [7], SHORT
        batch = simulate_batch(law, [TUNED], PLANTS, seeds, rig=RIG, profile=profile, record=ALL)
    assert batch.runs == len(PLANTS) * batch.shape[1] * len(seeds)
    assert not batch.unmodelled.any()
    for p, plant in enumerate(PLANTS):
        # Every plant against the runtime, the seeds alternating over the plants (each
        # seed on two plants): the batch draws each seed's noise for every plant alike.
        s = p % len(seeds)
        run = simulate(
            sim_plan(controller=law, gains=TUNED, profile=profile, plant=plant, seed=seeds[s])
        )
        assert_same(batch, row(batch, p, 0, s), run.samples)


@pytest.mark.parametrize("law", ["ntsmc", "tsmc", "smc"])
def test_batch_equals_scalar_with_the_paper_gains_limit_cycle(
    law: str, request: pytest.FixtureRequest
) -> None:
    # Rail-to-rail switching is the hardest case for agreement: any rounding shows.
    if law == "ntsmc":  # the paper gains are gain set 1 of the shared batch, seed 1
        batch = request.getfixturevalue("ntsmc_paper")
        i = row(batch, 0, 1, SEEDS.index(1))
    else:
        plants = [RIG.hardware.plant]
        batch = simulate_batch(law, [PAPER_GAINS], plants, rig=RIG, profile=PAPER, record=ALL)
        i = 0
    run = simulate(sim_plan(controller=law, gains=PAPER_GAINS, profile=PAPER, seed=1))
    assert_same(batch, i, run.samples)


def test_every_run_has_its_own_gains() -> None:
    base = TUNED
    assert base.ntsmc is not None
    other = dataclasses.replace(base, ntsmc=dataclasses.replace(base.ntsmc, k=0.08, h2=0.03))
    batch = simulate_batch("ntsmc", [base, other], [EQ31], rig=RIG, profile=SHORT, record=ALL)
    assert batch.shape == (1, 2, 1)
    for i, g in enumerate([base, other]):
        run = simulate(sim_plan(controller="ntsmc", gains=g, profile=SHORT, plant=EQ31))
        assert_same(batch, i, run.samples)
    assert not np.allclose(batch["u_v"][0], batch["u_v"][1])


@pytest.mark.parametrize(
    "path", [{"setpoint_filter_tau_s": 20.0}, {"setpoint_ramp_pct_per_s": 0.5}]
)
def test_setpoint_path_filter_and_ramp(path: dict[str, float]) -> None:
    gains = TUNED
    run_cfg = typedload.replace(RunConfig(), path, source="test")
    ramp_v = path.get("setpoint_ramp_pct_per_s", 0.0) * 0.05
    batch = simulate_batch(
        "ntsmc",
        [gains],
        [RIG.hardware.plant],
        rig=RIG,
        profile=SHORT,
        setpoint_tau_s=path.get("setpoint_filter_tau_s", 0.0),
        setpoint_ramp_v_per_s=ramp_v,
        record=(*ALL, "r_v"),
    )
    run = simulate(sim_plan(controller="ntsmc", gains=gains, profile=SHORT, run=run_cfg))
    assert_same(batch, 0, run.samples)
    assert np.max(np.abs(batch["r_v"][0] - run.samples["setpoint_pct"] / 20.0)) < 1e-12


def test_hh_trip_is_latched_at_zero_volts_as_in_the_runtime() -> None:
    alarms = dataclasses.replace(RIG.alarms, hh_pct=41.5, h_pct=41.0)
    rig = dataclasses.replace(RIG, alarms=alarms)
    gains = PAPER_GAINS  # overshoots 40 % by ~3 %
    profile = Profile(name="hold40", duration_s=300.0, setpoints=PAPER.setpoints[:1])
    batch = simulate_batch(
        "ntsmc", [gains], [RIG.hardware.plant], rig=rig, profile=profile, record=ALL
    )
    assert batch.tripped[0]
    plan = sim_plan(controller="ntsmc", gains=gains, rig=rig, profile=profile)
    run = simulate(plan)
    assert run.result.trips == 1
    assert_same(batch, 0, run.samples)
    assert np.all(batch["u_v"][0][-100:] == 0.0)


def test_a_signal_outside_ne43_is_flagged_unmodelled() -> None:
    sensor = dataclasses.replace(RIG.hardware.sensor, offset_v=-0.3)
    rig = dataclasses.replace(RIG, hardware=dataclasses.replace(RIG.hardware, sensor=sensor))
    batch = simulate_batch(
        "pid",
        [TUNED],
        [RIG.hardware.plant],
        rig=rig,
        setpoints=[(0.0, 40.0)],
        duration_s=5.0,
    )
    assert batch.unmodelled.all()


def _result(u: np.ndarray, level: np.ndarray, target: np.ndarray, dt: float) -> BatchResult:
    n = u.shape[0]
    return BatchResult(
        t_s=np.arange(target.size) * dt,
        target_v=target,
        columns={"u_v": u, "level_v": level},
        plant_index=np.zeros(n, dtype=int),
        gain_index=np.arange(n),
        seed=np.ones(n, dtype=int),
        tripped=np.zeros(n, dtype=bool),
        unmodelled=np.zeros(n, dtype=bool),
        period_s=dt,
        limits=(0.0, 5.0),
    )


def test_metrics_on_known_signals() -> None:
    dt = 0.5
    k = np.arange(201)  # 100 s
    target = np.where(k < 100, 2.0, 2.5)
    # Run 0: level sits 0.1 V low all the way; u alternates 0/5 V every sample.
    # Run 1: level equals the setpoint except 10 samples after the step; u at 5 V for 4 s.
    level0 = target - 0.1
    level1 = target.copy()
    level1[100:110] = 2.0
    u0 = np.where(k % 2 == 0, 0.0, 5.0)
    u1 = np.where(k < 8, 5.0, 3.0)
    m = compute(_result(np.stack([u0, u1]), np.stack([level0, level1]), target, dt))
    assert m["iae"] == pytest.approx([0.1 * 201 * dt, 0.5 * 10 * dt])
    assert m["ise"] == pytest.approx([0.01 * 201 * dt, 0.25 * 10 * dt])
    assert m["tv_per_s"] == pytest.approx([5.0 * 200 / 100.0, 2.0 / 100.0])
    assert m["initial_at_max_s"] == pytest.approx([0.0, 4.0])
    assert m["clamp_s"] == pytest.approx([201 * dt, 4.0])
    assert m["steady_dev_pct"] == pytest.approx([2.0, 10.0])  # run 1: window is the whole step
    assert m["ts1_s"][1] == pytest.approx(5.0)
    assert np.isnan(m["ts1_s"][0])  # run 0 never enters a ±2 % band of its step
    assert m["unsettled_steps"].tolist() == [2.0, 0.0]


def test_other_period_and_a_noise_free_sensor() -> None:
    sensor = dataclasses.replace(RIG.hardware.sensor, noise_rms_v=0.0)
    rig = dataclasses.replace(RIG, hardware=dataclasses.replace(RIG.hardware, sensor=sensor))
    gains = TUNED
    profile = dataclasses.replace(SHORT, duration_s=120.0)
    batch = simulate_batch(
        "pid",
        [gains],
        [EQ31, TorricelliPlant()],
        rig=rig,
        profile=profile,
        period_s=0.05,
        record=ALL,
    )
    assert batch.t_s.size == 2401
    for i, plant in enumerate([EQ31, TorricelliPlant()]):
        run = simulate(
            sim_plan(
                controller="pid", gains=gains, rig=rig, profile=profile, plant=plant, period_s=0.05
            )
        )
        assert_same(batch, i, run.samples)


# --- the elements added for the default gains (docs/control.md) ---------------------------

LOADED = Profile(
    name="loaded",
    duration_s=300.0,
    setpoints=(SetpointChange(0.0, 40.0), SetpointChange(150.0, 50.0)),
    disturbances=(Disturbance(220.0, 10.0, 1.2),),
    loads=(LoadStep(100.0, None, -0.5), LoadStep(250.0, 20.0, 0.3)),
)


REFERENCE = {
    "reference_gain": 0.6,
    "reference_tau_s": 40.0,
    "reference_dead_time_s": 3.05,  # not a whole number of periods
    "reference_lag_s": 2.0,
}


def _with_ntsmc(**changes: float) -> GainSet:
    assert TUNED.ntsmc is not None
    return dataclasses.replace(TUNED, ntsmc=dataclasses.replace(TUNED.ntsmc, **changes))


ELEMENTS: list[dict[str, float]] = [
    {"setpoint_weight": 0.6},
    {"tracking_s": 3.0},
    {"tracking_s": 0.05},  # dt/T_t > 1: the jump to the edge
    {"setpoint_tau_s": 8.0},
    {"model_weight_a": 0.1, "model_weight_b": 0.0},
    {"feedforward_weight": 0.5, "model_weight_b": 0.5},
    {"setpoint_weight": 1.3, "tracking_s": 10.0, "setpoint_tau_s": 2.0},
    REFERENCE,
    {**REFERENCE, "reference_headroom_v": 0.7, "reference_lag_s": 0.5},
    {**REFERENCE, "reference_weight": 0.4, "level_tau_s": 1.5},
    {**REFERENCE, "reference_gain_range": 1.5, "level_tau_s": 0.3},
    {"level_tau_s": 0.8},
    {**REFERENCE, "reference_dead_time_s": 0.0, "tracking_s": 2.0},
    {**REFERENCE, "derivative_tau_s": 3.0, "setpoint_tau_s": 4.0},
]
ELEMENT_PLANTS: list[Plant] = [RIG.hardware.plant, TorricelliPlant()]


@pytest.fixture(scope="module")
def element_batch() -> BatchResult:
    """Every element variant and, last, the plain tuned gains, on both plants, in one
    batch (its cost is per cycle, not per run). Runs with and without the reference
    model share the array law here, as they do in a tuning batch."""
    gains = [_with_ntsmc(**changes) for changes in ELEMENTS] + [TUNED]
    return simulate_batch("ntsmc", gains, ELEMENT_PLANTS, [3], rig=RIG, profile=LOADED, record=ALL)


@pytest.mark.parametrize("changes", ELEMENTS)
def test_batch_equals_scalar_with_each_new_ntsmc_element(
    changes: dict[str, float], element_batch: BatchResult
) -> None:
    g = ELEMENTS.index(changes)
    gains = _with_ntsmc(**changes)
    # Against the runtime on one plant per element, the plants alternating over the
    # elements (each plant seven times): the law sees only the measurement.
    p = g % len(ELEMENT_PLANTS)
    run = simulate(
        sim_plan(controller="ntsmc", gains=gains, profile=LOADED, plant=ELEMENT_PLANTS[p], seed=3)
    )
    assert_same(element_batch, row(element_batch, p, g), run.samples)
    # The element changes the run (it is not silently ignored on either side), on both plants.
    plain = len(ELEMENTS)
    for q in range(len(ELEMENT_PLANTS)):
        u = element_batch["u_v"]
        assert not np.allclose(u[row(element_batch, q, plain)], u[row(element_batch, q, g)])


@pytest.mark.parametrize("law", LAWS)
def test_batch_equals_scalar_with_load_steps(law: str) -> None:
    gains = TUNED
    batch = simulate_batch(law, [gains], [EQ31], [5], rig=RIG, profile=LOADED, record=ALL)
    run = simulate(sim_plan(controller=law, gains=gains, profile=LOADED, plant=EQ31, seed=5))
    assert_same(batch, 0, run.samples)


def test_a_load_step_lowers_the_level_of_an_open_loop_tank() -> None:
    # PID with no gains at all holds u at 0: only the load moves the plant, by K·load.
    gains = dataclasses.replace(TUNED, pid=PidGains(kp=0.0, ki=0.0, kd=0.0))
    profile = Profile(
        name="load-only",
        duration_s=400.0,
        setpoints=(SetpointChange(0.0, 0.0),),
        loads=(LoadStep(10.0, None, 1.0),),
    )
    noiseless = dataclasses.replace(
        RIG,
        hardware=dataclasses.replace(
            RIG.hardware, sensor=dataclasses.replace(RIG.hardware.sensor, noise_rms_v=0.0)
        ),
    )
    batch = simulate_batch(
        "pid",
        [gains],
        [RIG.hardware.plant],
        rig=noiseless,
        profile=profile,
        record=("u_v", "true_level_v"),
    )
    assert np.all(batch["u_v"][0] == 0.0)
    level = batch["true_level_v"][0]
    assert level[int(10 / 0.1)] == 0.0
    assert abs(level[-1] - 0.64) < 0.01  # K·1 V after ~11 time constants


def test_profile_setpoint_path_is_honoured_without_arguments() -> None:
    # tune, sweep and the gains table pass only the profile: its ramp must apply.
    gains = TUNED
    ramped = dataclasses.replace(SHORT, setpoint_ramp_pct_per_s=0.5)
    batch = simulate_batch("ntsmc", [gains], [EQ31], rig=RIG, profile=ramped, record=(*ALL, "r_v"))
    run = simulate(sim_plan(controller="ntsmc", gains=gains, profile=ramped, plant=EQ31))
    assert_same(batch, 0, run.samples)
    assert batch["r_v"][0][10] < 0.1  # 1 s into a 0.025 V/s ramp, not the 2 V step


SMITH_EQ29 = PredictorModel(gain=0.64, tau_s=35.0, dead_time_s=4.0)


@pytest.mark.parametrize("law", LAWS)
def test_batch_equals_scalar_with_the_smith_predictor(law: str) -> None:
    nominal = dataclasses.replace(PAPER, duration_s=300.0)  # step and settling, cheap
    profiles = (nominal, dataclasses.replace(nominal, plant=load_profile("paper-robust")[0].plant))
    # Both plants in one batch (the batch runs the plants it is given, not the profile's).
    batch = simulate_batch(
        law,
        [TUNED],
        [prof.plant or RIG.hardware.plant for prof in profiles],
        rig=RIG,
        profile=nominal,
        predictor=SMITH_EQ29,
        record=("u_v", "level_v", "s"),
    )
    for p, prof in enumerate(profiles):
        plan = dataclasses.replace(
            sim_plan(controller=law, gains=TUNED, profile=prof), predictor=SMITH_EQ29
        )
        scalar = simulate(plan).samples
        for col in ("u_v", "level_v", "s"):
            assert np.max(np.abs(batch[col][row(batch, p)] - scalar[col])) <= 1e-9
