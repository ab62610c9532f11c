"""The batch lock-step loop: the scalar runtime's cycle over arrays of runs.

Per cycle k, as ``Runtime._loop`` with a ``SimRig`` in lock-step:
plant step with the output held since the last cycle (+ profile load) → level
(+ profile measurement offset) → transmitter → I/V, offset, noise, 12-bit ADC → scaling → HH alarm
(trip: 0 V, latched) → derivative filter → setpoint path → [Smith predictor] →
law → clamp → hold. Runs are the product plants × gain sets × seeds.

What the batch does not model (the scalar runtime does): operator commands,
injected faults other than the profile's measurement offsets and loads, and the
NE43 HOLD of a reading outside 3.6–21 mA — a run whose signal ever leaves that band is flagged
``unmodelled`` (its samples are then not those of the scalar runtime).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tankctl.batch.laws import BATCH_LAWS, BatchLaw, ScalarLaws, ntsmc_array
from tankctl.batch.plants import BatchPlants
from tankctl.config import (
    ActuatorSim,
    GainSet,
    Plant,
    PredictorModel,
    Profile,
    RigConfig,
    SimHardware,
)
from tankctl.control.derivative import DerivativeArray
from tankctl.control.predictor import SmithArray, predictor_models
from tankctl.control.setpoint import SetpointArray
from tankctl.core.ondelay import OnDelayArray
from tankctl.core.units import NE43_HIGH_V, NE43_LOW_V, PCT_PER_V, SPAN_V, pct_to_v
from tankctl.hal.sim.actuator import ActuatorArray
from tankctl.hal.sim.faults import FaultSet
from tankctl.hal.sim.plants import FopdtArray, outflow_factor_at
from tankctl.hal.sim.sensor import SensorChainArray

Array = np.ndarray

COLUMNS = ("u_v", "u_unclamped_v", "s", "level_v", "r_v", "true_level_v")


@dataclass
class BatchResult:
    """Samples of every run: arrays shaped (runs, cycles); run i is the combination
    (plant_index[i], gain_index[i], seed[i])."""

    t_s: Array
    target_v: Array
    """The setpoint schedule (before the setpoint path), per cycle."""
    columns: dict[str, Array]
    plant_index: Array
    gain_index: Array
    seed: Array
    tripped: Array
    """The run tripped (HH alarm or a non-finite law output): 0 V from then on."""
    unmodelled: Array
    """The signal left the NE43 band: the scalar runtime would have held the output."""
    period_s: float
    limits: tuple[float, float]
    shape: tuple[int, int, int] = (0, 0, 0)
    """(plants, gain sets, seeds)."""
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def runs(self) -> int:
        return int(self.plant_index.size)

    def __getitem__(self, name: str) -> Array:
        return self.columns[name]


def profile_setpoint_path(profile: Profile | None) -> tuple[float, float]:
    """(filter τ s, ramp V/s) of a profile's setpoint path (0, 0: steps), as
    ``Profile.setpoint_path`` gives the runtime."""
    if profile is None:
        return 0.0, 0.0
    if profile.setpoint_ramp_pct_per_s is not None:
        return 0.0, pct_to_v(profile.setpoint_ramp_pct_per_s)
    if profile.setpoint_filter_tau_s is not None:
        return profile.setpoint_filter_tau_s, 0.0
    return 0.0, 0.0


def setpoint_schedule(
    setpoints: Sequence[tuple[float, float]], n_cycles: int, period_s: float
) -> tuple[Array, Array]:
    """(t_s, target volts) per cycle, as the runtime applies a profile's setpoints."""
    period_ns = round(period_s * 1e9)
    t_s = np.array([k * period_ns / 1e9 for k in range(n_cycles)])
    ordered = sorted(setpoints)
    target = np.empty(n_cycles)
    current = pct_to_v(ordered[0][1])  # build_runtime starts the path at the first setpoint
    nxt = 0
    for k in range(n_cycles):
        while nxt < len(ordered) and ordered[nxt][0] <= t_s[k]:
            current = pct_to_v(ordered[nxt][1])
            nxt += 1
        target[k] = current
    return t_s, target


def disturbance_schedule(profile: Profile | None, n_cycles: int, period_s: float) -> Array:
    """Level added by the profile's disturbances per cycle (volts), as SimRig reads it."""
    bump = np.zeros(n_cycles)
    if profile is None or not profile.disturbances:
        return bump
    faults = FaultSet((), profile.disturbances)
    for k in range(n_cycles):
        value = faults.active("disturbance", k * period_s)
        if value is not None:
            bump[k] = pct_to_v(value)
    return bump


def load_schedule(profile: Profile | None, n_cycles: int, period_s: float) -> Array:
    """Volts added at the plant's input per cycle by the profile's loads, as SimRig adds
    them on the plant step that ends at cycle k (t = k·period)."""
    load = np.zeros(n_cycles)
    if profile is None or not profile.loads:
        return load
    faults = FaultSet((), (), profile.loads)
    for k in range(1, n_cycles):
        load[k] = faults.active("load", k * period_s) or 0.0
    return load


def valve_schedule(profile: Profile | None, n_cycles: int, period_s: float) -> Array:
    """The outflow factor per cycle of the profile's valve changes, as SimRig applies it
    on the plant step that ends at cycle k (t = k·period)."""
    factor = np.ones(n_cycles)
    if profile is None or not profile.valves:
        return factor
    valves = sorted((v.t_s, v.outflow_factor) for v in profile.valves)
    for k in range(1, n_cycles):
        factor[k] = outflow_factor_at(valves, k * period_s)
    return factor


@dataclass
class _Loop:
    """Everything the cycle needs, built once by ``_setup``: the per-cycle schedules, the
    elements' array forms and the run state."""

    n_cycles: int
    dt: float
    t_s: Array
    target: Array
    bump: Array
    load: Array
    valve: Array
    drive: ActuatorArray | None
    plants: BatchPlants
    sensor: SensorChainArray
    sc_gain: float
    sc_offset: float
    hh_pct: float
    hh: OnDelayArray
    derivative: DerivativeArray
    path: SetpointArray
    smith: SmithArray | None
    law: BatchLaw | ScalarLaws
    out: dict[str, Array]
    u_prev: Array
    tripped: Array
    unmodelled: Array
    nan: Array


def simulate_batch(
    law: str,
    gains: Sequence[GainSet],
    plants: Sequence[Plant],
    seeds: Sequence[int] = (1,),
    *,
    rig: RigConfig | None = None,
    profile: Profile | None = None,
    setpoints: Sequence[tuple[float, float]] | None = None,
    duration_s: float | None = None,
    period_s: float = 0.1,
    setpoint_tau_s: float | None = None,
    setpoint_ramp_v_per_s: float | None = None,
    predictor: PredictorModel | None = None,
    record: Sequence[str] = ("u_v", "level_v"),
    actuators: Sequence[ActuatorSim] | None = None,
) -> BatchResult:
    """Run ``law`` for every plant × gain set × seed in lock-step; see the module doc.

    ``plants`` are the plant models to run (the rig's and the profile's plant are not
    used: pass them here); the rig gives the sensor chain, scaling, output limits and
    the HH alarm; the profile gives setpoints, disturbances, loads, the duration and
    its setpoint ramp or filter (``setpoint_*`` given here replace the profile's).
    Without either, each gain set's own setpoint filter for the law applies, as in
    ``Controller``. ``actuators`` (one per plant) replace the rig's pump drive
    (``hardware.actuator``) plant by plant.
    """
    if setpoint_tau_s is None and setpoint_ramp_v_per_s is None:
        setpoint_tau_s, setpoint_ramp_v_per_s = profile_setpoint_path(profile)
    rig = rig or RigConfig()
    if not isinstance(rig.hardware, SimHardware):
        raise ValueError("the batch simulator needs a sim rig (sensor chain, noise)")
    if setpoints is None:
        if profile is None or not profile.setpoints:
            raise ValueError("give setpoints or a profile with setpoints")
        setpoints = [(s.t_s, s.pct) for s in profile.setpoints]
    duration = duration_s if duration_s is not None else (profile.duration_s if profile else None)
    if duration is None:
        raise ValueError("a batch run needs a duration")
    for name in record:
        if name not in COLUMNS:
            raise ValueError(f"unknown column {name!r} (choose from {', '.join(COLUMNS)})")
    if law not in BATCH_LAWS and ":" not in law:
        from tankctl.laws.user import user_law_names

        if law not in user_law_names():
            raise ValueError(f"unknown controller {law!r}")

    n_plants, n_gains, n_seeds = len(plants), len(gains), len(seeds)
    p_idx, g_idx, s_idx = (
        a.ravel()
        for a in np.meshgrid(
            np.arange(n_plants), np.arange(n_gains), np.arange(n_seeds), indexing="ij"
        )
    )
    hw = rig.hardware
    assert isinstance(hw, SimHardware)
    drives = list(actuators) if actuators is not None else [hw.actuator] * n_plants
    if len(drives) != n_plants:
        raise ValueError("give one actuator per plant")
    loop = _setup(
        law,
        [gains[int(i)] for i in g_idx],
        [plants[int(i)] for i in p_idx],
        [drives[int(i)] for i in p_idx],
        list(seeds),
        s_idx,
        rig,
        profile,
        setpoints,
        math.floor(duration / period_s + 1e-9) + 1,
        period_s,
        setpoint_tau_s or 0.0,
        setpoint_ramp_v_per_s or 0.0,
        predictor,
        record,
    )
    for k in range(loop.n_cycles):
        _cycle(loop, k)
    return BatchResult(
        t_s=loop.t_s,
        target_v=loop.target,
        columns=loop.out,
        plant_index=p_idx,
        gain_index=g_idx,
        seed=np.asarray(seeds)[s_idx],
        tripped=loop.tripped,
        unmodelled=loop.unmodelled,
        period_s=period_s,
        limits=(rig.output.u_min_v, rig.output.u_max_v),
        shape=(n_plants, n_gains, n_seeds),
    )


def _setup(
    law: str,
    gain_rows: list[GainSet],
    plant_rows: list[Plant],
    actuator_rows: list[ActuatorSim],
    seeds: list[int],
    s_idx: Array,
    rig: RigConfig,
    profile: Profile | None,
    setpoints: Sequence[tuple[float, float]],
    n_cycles: int,
    period_s: float,
    setpoint_tau_s: float,
    setpoint_ramp_v_per_s: float,
    predictor: PredictorModel | None,
    record: Sequence[str],
) -> _Loop:
    """The schedules, each element's array form for every run, and the zeroed state."""
    hw = rig.hardware
    assert isinstance(hw, SimHardware)
    n = len(gain_rows)
    t_s, target = setpoint_schedule(setpoints, n_cycles, period_s)
    drive = (
        None if all(d.is_ideal for d in actuator_rows) else ActuatorArray(actuator_rows, period_s)
    )
    tau_d = np.array([g.derivative_tau_for(law) for g in gain_rows])
    batch_law: BatchLaw | ScalarLaws
    if law in BATCH_LAWS:
        sections = [g.for_law(law) for g in gain_rows]
        models = [g.model for g in gain_rows]
        if law == "ntsmc":  # its reference model filters y_ref as θ̇ is filtered
            batch_law = ntsmc_array(sections, models, rig.output, tau_d)
        else:
            batch_law = BATCH_LAWS[law](sections, models, rig.output)
    else:  # a user's law: its scalar form in a loop
        batch_law = ScalarLaws(law, gain_rows, rig.output)
    smith = None
    if predictor is not None:
        fast, slow = (FopdtArray([m] * n, period_s) for m in predictor_models(predictor))
        smith = SmithArray(fast, slow, tau_d)
    # Per run: the run's filter, else (no ramp either) the gain set's own for the law.
    if setpoint_tau_s == 0.0 and setpoint_ramp_v_per_s == 0.0:
        tau_r = np.array([g.setpoint_tau_for(law) for g in gain_rows])
    else:
        tau_r = np.full(n, setpoint_tau_s)
    return _Loop(
        n_cycles=n_cycles,
        dt=period_s,
        t_s=t_s,
        target=target,
        bump=disturbance_schedule(profile, n_cycles, period_s),
        load=load_schedule(profile, n_cycles, period_s),
        valve=valve_schedule(profile, n_cycles, period_s),
        drive=drive,
        plants=BatchPlants(plant_rows, period_s),
        sensor=SensorChainArray(hw.sensor, seeds, s_idx, n_cycles),
        sc_gain=rig.scaling.gain,
        sc_offset=rig.scaling.offset_v,
        hh_pct=rig.alarms.hh_pct,
        hh=OnDelayArray(n, rig.alarms.delay_s),
        derivative=DerivativeArray(tau_d),
        path=SetpointArray(tau_r, setpoint_ramp_v_per_s, period_s),
        smith=smith,
        law=batch_law,
        out={name: np.empty((n, n_cycles)) for name in record},
        u_prev=np.zeros(n),
        tripped=np.zeros(n, dtype=bool),
        unmodelled=np.zeros(n, dtype=bool),
        nan=np.full(n, np.nan),
    )


def _cycle(st: _Loop, k: int) -> None:
    """Cycle k of every run, in the runtime's order (module doc), recorded in ``st.out``."""
    if k == 0:
        level = st.plants.level_v
    else:
        if st.valve[k] != st.valve[k - 1]:
            st.plants.set_outflow_factor(float(st.valve[k]))
        flow = st.u_prev if st.drive is None else st.drive.step(st.u_prev)
        load = st.load[k]
        level = st.plants.step(flow + load if load != 0.0 else flow)
    bump = st.bump[k]
    true = np.minimum(level + bump, SPAN_V) if bump != 0.0 else level
    ai = st.sensor.ai_volts(true, k)
    theta = st.sc_gain * (ai - st.sc_offset)  # tankctl.hal.scaling.to_reading
    st.unmodelled |= (ai < NE43_LOW_V) | (ai > NE43_HIGH_V)

    # HH alarm with its on-delay (the rule of tankctl/core/ondelay.py, as
    # SafetyMonitor's alarms run it): trips, latched.
    st.tripped |= st.hh.update(theta * PCT_PER_V > st.hh_pct, float(st.t_s[k]))

    dt = st.dt
    theta_dot = st.derivative.update(theta, dt)
    r, r_dot, r_ddot = st.path.update(float(st.target[k]), theta)
    theta_law, theta_dot_law = theta, theta_dot
    if st.smith is not None:
        theta_law, theta_dot_law = st.smith.update(theta, theta_dot, st.u_prev, dt)

    u, u_raw, s = st.law.update(r, r_dot, r_ddot, theta_law, theta_dot_law, dt)
    tripped = st.tripped
    bad = np.isnan(u_raw) & ~tripped
    if tripped.any() or bad.any():
        u = np.where(tripped | bad, 0.0, u)
        u_raw = np.where(tripped, st.nan, u_raw)
        s = np.where(tripped, st.nan, s)
        st.tripped = tripped | bad
    st.u_prev = u

    out = st.out
    if out:
        for name, value in (
            ("u_v", u),
            ("level_v", theta),
            ("u_unclamped_v", u_raw),
            ("s", s),
            ("r_v", r),
            ("true_level_v", true),
        ):
            if name in out:
                out[name][:, k] = value
