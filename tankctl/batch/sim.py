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
from tankctl.batch.plants import BatchPlants, FopdtGroup
from tankctl.config import (
    GainSet,
    Plant,
    PredictorModel,
    Profile,
    RigConfig,
    SimHardware,
)
from tankctl.core.units import (
    LOOP_HIGH_MA,
    LOOP_LOW_MA,
    NE43_HIGH_V,
    NE43_LOW_V,
    SPAN_V,
    pct_to_v,
)
from tankctl.hal.sim.faults import FaultSet
from tankctl.hal.sim.sensor import LT_MAX_MA, LT_MIN_MA
from tankctl.runtime.predictor import predictor_models

Array = np.ndarray

# The unit conversions of tankctl.core.units, over arrays (same arithmetic).
_MA_PER_V = (LOOP_HIGH_MA - LOOP_LOW_MA) / SPAN_V
_V_PER_MA = SPAN_V / (LOOP_HIGH_MA - LOOP_LOW_MA)
_PCT_PER_V = 100.0 / SPAN_V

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


def noise_matrix(seeds: Sequence[int], n_cycles: int) -> Array:
    """Standard normal draws per (cycle, seed): the rig's NoiseStream, one per read."""
    out = np.empty((n_cycles, len(seeds)))
    for j, seed in enumerate(seeds):
        out[:, j] = np.random.default_rng(seed).standard_normal(n_cycles)
    return out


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
) -> BatchResult:
    """Run ``law`` for every plant × gain set × seed in lock-step; see the module doc.

    ``plants`` are the plant models to run (the rig's and the profile's plant are not
    used: pass them here); the rig gives the sensor chain, scaling, output limits and
    the HH alarm; the profile gives setpoints, disturbances, loads, the duration and
    its setpoint ramp or filter (``setpoint_*`` given here replace the profile's).
    Without either, each gain set's own setpoint filter for the law applies, as in
    ``Controller``.
    """
    if setpoint_tau_s is None and setpoint_ramp_v_per_s is None:
        setpoint_tau_s, setpoint_ramp_v_per_s = profile_setpoint_path(profile)
    setpoint_tau_s = setpoint_tau_s or 0.0
    setpoint_ramp_v_per_s = setpoint_ramp_v_per_s or 0.0
    rig = rig or RigConfig()
    hw = rig.hardware
    if not isinstance(hw, SimHardware):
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
    n = p_idx.size
    n_cycles = math.floor(duration / period_s + 1e-9) + 1
    t_s, target = setpoint_schedule(setpoints, n_cycles, period_s)
    bump = disturbance_schedule(profile, n_cycles, period_s)
    load = load_schedule(profile, n_cycles, period_s)

    # Sensor chain (tankctl.hal.sim.sensor.SensorChain, tankctl.hal.scaling.to_reading).
    sensor = hw.sensor
    noise_rms = sensor.noise_rms_v
    noise = noise_matrix(list(seeds), n_cycles) if noise_rms > 0.0 else None
    lsb = (sensor.ai_max_v - sensor.ai_min_v) / (1 << sensor.bits)
    top = float((1 << sensor.bits) - 1)
    ai_min = sensor.ai_min_v
    sc_gain, sc_offset = rig.scaling.gain, rig.scaling.offset_v
    hh_pct, hh_delay = rig.alarms.hh_pct, rig.alarms.delay_s
    lo, hi = rig.output.u_min_v, rig.output.u_max_v

    plant_models = BatchPlants([plants[int(i)] for i in p_idx], period_s)
    gain_rows = [gains[int(i)] for i in g_idx]
    batch_law: BatchLaw | ScalarLaws
    tau_d = np.array([g.derivative_tau_for(law) for g in gain_rows])
    if law in BATCH_LAWS:
        sections = [g.for_law(law) for g in gain_rows]
        models = [g.model for g in gain_rows]
        if law == "ntsmc":  # its reference model filters y_ref as θ̇ is filtered
            batch_law = ntsmc_array(sections, models, rig.output, tau_d)
        else:
            batch_law = BATCH_LAWS[law](sections, models, rig.output)
    else:  # a user's law: its scalar form in a loop
        batch_law = ScalarLaws(law, gain_rows, rig.output)
    fast = slow = None
    if predictor is not None:
        fast, slow = (FopdtGroup([m] * n, period_s) for m in predictor_models(predictor))
    corr_d = np.zeros(n)
    corr_last = np.zeros(n)

    out = {name: np.empty((n, n_cycles)) for name in record}
    want = set(record)
    deriv = np.zeros(n)
    last_theta = np.zeros(n)
    r_state = np.zeros(n)
    # Per run: the run's filter, else (no ramp either) the gain set's own for the law.
    if setpoint_tau_s == 0.0 and setpoint_ramp_v_per_s == 0.0:
        tau_r = np.array([g.setpoint_tau_for(law) for g in gain_rows])
    else:
        tau_r = np.full(n, setpoint_tau_s)
    filtered = tau_r > 0.0
    safe_tau = np.where(filtered, tau_r, 1.0)
    path_exp = np.where(filtered, np.exp(-period_s / safe_tau), 0.0)
    ramp_step = setpoint_ramp_v_per_s * period_s
    u_prev = np.zeros(n)
    tripped = np.zeros(n, dtype=bool)
    unmodelled = np.zeros(n, dtype=bool)
    hh_since = np.full(n, np.nan)
    dt = period_s
    zeros = np.zeros(n)
    nan = np.full(n, np.nan)

    for k in range(n_cycles):
        if k == 0:
            level = plant_models.level_v
        else:
            level = plant_models.step(u_prev + load[k] if load[k] != 0.0 else u_prev)
        true = np.minimum(level + bump[k], SPAN_V) if bump[k] != 0.0 else level
        ma = LOOP_LOW_MA + true * _MA_PER_V
        ma = np.where(ma < LT_MIN_MA, LT_MIN_MA, np.where(ma > LT_MAX_MA, LT_MAX_MA, ma))
        v = (ma - LOOP_LOW_MA) * _V_PER_MA + sensor.offset_v
        if noise is not None:
            v = v + noise_rms * noise[k, s_idx]
        code = np.where(v > ai_min, np.floor((v - ai_min) / lsb + 0.5), 0.0)
        ai = ai_min + np.minimum(code, top) * lsb
        theta = sc_gain * (ai - sc_offset)
        unmodelled |= (ai < NE43_LOW_V) | (ai > NE43_HIGH_V)

        # HH alarm with its on-delay (SafetyMonitor._check_alarms): trips, latched.
        t_now = t_s[k]
        beyond = theta * _PCT_PER_V > hh_pct
        hh_since = np.where(beyond, np.where(np.isnan(hh_since), t_now, hh_since), np.nan)
        tripped |= beyond & (t_now - hh_since >= hh_delay)

        # Derivative filter (controller.DerivativeFilter) and setpoint path.
        if k > 0:
            deriv = (tau_d * deriv + theta - last_theta) / (tau_d + dt)
        last_theta = theta
        tgt = target[k]
        if filtered.any():
            if k == 0:
                r_state = theta.copy()
            r_state = np.where(filtered, tgt + (r_state - tgt) * path_exp, tgt)
            r = r_state
            r_dot = np.where(filtered, (tgt - r) / safe_tau, 0.0)
            r_ddot = np.where(filtered, -r_dot / safe_tau, 0.0)
        elif setpoint_ramp_v_per_s > 0.0:
            if k == 0:
                r_state = theta.copy()
            gap = tgt - r_state
            arrived = np.abs(gap) <= ramp_step
            r_dot = np.where(arrived, 0.0, np.copysign(setpoint_ramp_v_per_s, gap))
            r_state = np.where(arrived, tgt, r_state + np.copysign(ramp_step, gap))
            r = r_state
            r_ddot = zeros
        else:
            r = np.full(n, tgt)
            r_dot = r_ddot = zeros

        theta_law, theta_dot_law = theta, deriv
        if fast is not None and slow is not None:
            if k > 0:
                fast.step(u_prev)
                slow.step(u_prev)
            corr = fast.level_v - slow.level_v
            if k > 0:
                corr_d = (tau_d * corr_d + corr - corr_last) / (tau_d + dt)
            corr_last = corr
            theta_law = theta + corr
            theta_dot_law = deriv + corr_d

        u, u_raw, s = batch_law.update(r, r_dot, r_ddot, theta_law, theta_dot_law, dt)
        bad = np.isnan(u_raw) & ~tripped
        if tripped.any() or bad.any():
            u = np.where(tripped | bad, 0.0, u)
            u_raw = np.where(tripped, nan, u_raw)
            s = np.where(tripped, nan, s)
            tripped |= bad
        u_prev = u

        if want:
            if "u_v" in want:
                out["u_v"][:, k] = u
            if "level_v" in want:
                out["level_v"][:, k] = theta
            if "u_unclamped_v" in want:
                out["u_unclamped_v"][:, k] = u_raw
            if "s" in want:
                out["s"][:, k] = s
            if "r_v" in want:
                out["r_v"][:, k] = r
            if "true_level_v" in want:
                out["true_level_v"][:, k] = true

    return BatchResult(
        t_s=t_s,
        target_v=target,
        columns=out,
        plant_index=p_idx,
        gain_index=g_idx,
        seed=np.asarray(seeds)[s_idx],
        tripped=tripped,
        unmodelled=unmodelled,
        period_s=period_s,
        limits=(lo, hi),
        shape=(n_plants, n_gains, n_seeds),
    )
