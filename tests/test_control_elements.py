"""The elements added to the paper's laws for the default gains (docs/control.md):
setpoint weight, model weights, back-calculation, the gain set's setpoint filter,
PID back-calculation; the load disturbance in the virtual tank."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tankctl.config import (
    FaultSpec,
    GainSet,
    LoadStep,
    NtsmcGains,
    OutputLimits,
    PidGains,
    Profile,
    SetpointChange,
    load_gains,
)
from tankctl.core.errors import UsageError
from tankctl.hal.sim.faults import FaultSet, parse_fault
from tankctl.laws import LawInput, make_law
from tankctl.laws.base import sig
from tankctl.laws.ntsmc import TRACK_Z
from tankctl.runtime.controller import Controller
from tankctl.runtime.lockstep import sim_plan, simulate

LIMITS = OutputLimits()
BASE = load_gains("tuned")[0]


def with_ntsmc(**changes: float) -> GainSet:
    assert BASE.ntsmc is not None
    return dataclasses.replace(BASE, ntsmc=dataclasses.replace(BASE.ntsmc, **changes))


def test_the_defaults_of_the_added_elements_are_the_papers_law() -> None:
    g = NtsmcGains()
    assert (g.setpoint_weight, g.model_weight_a, g.model_weight_b) == (1.0, 1.0, 1.0)
    assert (g.tracking_s, g.setpoint_tau_s, g.feedforward_weight) == (0.0, 0.0, 0.0)
    assert PidGains().tracking_s == 0.0


def test_setpoint_weight_changes_only_the_output_term_not_the_integral() -> None:
    x = LawInput(2.0, 0.0, 0.0, 1.99, 0.01, 0.1)
    plain = make_law("ntsmc", BASE, LIMITS)
    weighted = make_law("ntsmc", with_ntsmc(setpoint_weight=0.999), LIMITS)
    a, b = plain.update(x), weighted.update(x)
    assert 0.0 < b.u_raw_v < a.u_raw_v < 5.0  # both inside the limits: I moves in both
    assert plain.integral != 0.0  # type: ignore[attr-defined]
    # I integrates g of the true error in both.
    assert weighted.integral == plain.integral  # type: ignore[attr-defined]
    g = BASE.ntsmc
    assert g is not None
    e, e_w, e_dot = 2.0 - 1.99, 0.999 * 2.0 - 1.99, -0.01

    def gfun(err: float) -> float:
        return g.h1 * sig(err, g.alpha) + g.h2 * err + g.h3 * err**3 + g.h4 * sig(e_dot, g.beta)

    c = BASE.model.c
    assert b.u_raw_v - a.u_raw_v == pytest.approx((gfun(e_w) - gfun(e)) / c, rel=1e-9)


def test_model_weights_scale_the_equivalent_control_terms() -> None:
    x = LawInput(2.0, 0.0, 0.0, 1.9, 0.02, 0.1)
    a = make_law("ntsmc", BASE, LIMITS).update(x)
    b = make_law("ntsmc", with_ntsmc(model_weight_a=0.25, model_weight_b=0.0), LIMITS).update(x)
    m = BASE.model
    expected = (0.75 * m.a * 0.02 + m.b * 1.9) / m.c
    assert a.u_raw_v - b.u_raw_v == pytest.approx(expected, rel=1e-9)


def test_feedforward_adds_b_times_the_target() -> None:
    x = LawInput(2.0, 0.0, 0.0, 1.9, 0.0, 0.1)
    a = make_law("ntsmc", with_ntsmc(model_weight_b=0.0), LIMITS).update(x)
    b = make_law("ntsmc", with_ntsmc(model_weight_b=0.0, feedforward_weight=0.5), LIMITS).update(x)
    m = BASE.model
    assert b.u_raw_v - a.u_raw_v == pytest.approx(0.5 * m.b * 2.0 / m.c, rel=1e-9)


def test_back_calculation_tracks_the_edge_that_puts_u_at_the_limit() -> None:
    gains = with_ntsmc(tracking_s=1.0, k=0.1, omega=1.0, model_weight_b=0.0)
    law = make_law("ntsmc", gains, LIMITS)
    x = LawInput(2.0, 0.0, 0.0, 1.0, 0.0, 0.1)  # e = 1 V: far into the upper clamp
    for _ in range(400):
        out = law.update(x)
        assert out.u_v == 5.0
    # Settled where I is the tracked edge (the limit out of reach: |tanh| = TRACK_Z)
    # plus what ∫g adds per step: I_edge + T_t·g.
    g = gains.ntsmc
    assert g is not None
    base = BASE.model.b * 0.0 + (g.h1 + g.h2 + g.h3)
    z = (BASE.model.c * 5.0 - base) / g.k
    edge = g.omega * math.atanh(max(-TRACK_Z, min(TRACK_Z, z)))
    assert law.integral == pytest.approx(edge + 1.0 * (g.h1 + g.h2 + g.h3), rel=1e-6)  # type: ignore[attr-defined]
    # The freeze rule would have left I at 0.
    frozen = make_law(
        "ntsmc", dataclasses.replace(gains, ntsmc=dataclasses.replace(g, tracking_s=0.0)), LIMITS
    )
    for _ in range(400):
        frozen.update(x)
    assert frozen.integral == 0.0  # type: ignore[attr-defined]


def test_back_calculation_reaches_the_limit_when_it_is_within_reach() -> None:
    # Small error, big K: some I puts u_raw exactly at 5 V; tracking with T_t = dt jumps there.
    gains = with_ntsmc(tracking_s=0.1, k=1.0, omega=1.0, h3=0.0)
    law = make_law("ntsmc", gains, LIMITS)
    law.integral = 50.0  # type: ignore[attr-defined]  # wound up: u_raw >> 5 V
    x = LawInput(2.0, 0.0, 0.0, 1.999, 0.0, 0.1)
    law.update(x)
    g = gains.ntsmc
    assert g is not None
    e = 0.001
    g_term = g.h1 * e**g.alpha + g.h2 * e + g.h4 * 0.0
    base = BASE.model.b * 1.999 + g_term
    edge = g.omega * math.atanh((BASE.model.c * 5.0 - base) / g.k)
    assert law.integral == pytest.approx(edge + 0.1 * g_term, rel=1e-9)  # type: ignore[attr-defined]
    out = law.update(x)
    assert out.u_raw_v == pytest.approx(5.0, abs=0.05)


def test_pid_back_calculation_unwinds_by_the_clamp_excess() -> None:
    gains = dataclasses.replace(BASE, pid=PidGains(kp=2.0, ki=0.1, kd=0.0, tracking_s=10.0))
    law = make_law("pid", gains, LIMITS)
    law.integral = 6.0  # type: ignore[attr-defined]
    out = law.update(LawInput(2.0, 0.0, 0.0, 1.5, 0.0, 0.1))  # u_raw = 1 + 6 = 7 V
    assert out.u_raw_v == pytest.approx(7.0)
    assert law.integral == pytest.approx(6.0 + 0.1 * 0.5 * 0.1 + 0.01 * (5.0 - 7.0))  # type: ignore[attr-defined]


def test_the_gain_sets_setpoint_filter_applies_unless_the_run_sets_a_path() -> None:
    gains = with_ntsmc(setpoint_tau_s=10.0)
    own = Controller(gains, LIMITS, "ntsmc")
    assert own.path.tau_s == 10.0
    ramped = Controller(gains, LIMITS, "ntsmc", setpoint_ramp_v_per_s=0.01)
    assert (ramped.path.tau_s, ramped.path.ramp_v_per_s) == (0.0, 0.01)
    run_filter = Controller(gains, LIMITS, "ntsmc", setpoint_tau_s=3.0)
    assert run_filter.path.tau_s == 3.0
    own.switch("pid")  # PID has no filter of its own
    assert own.path.tau_s == 0.0
    own.switch("ntsmc")
    assert own.path.tau_s == 10.0


# --- the load disturbance ----------------------------------------------------------------


def test_load_fault_parses_with_a_signed_value() -> None:
    spec = parse_fault("load@120:30=-0.5")
    assert (spec.kind, spec.t_s, spec.duration_s, spec.value) == ("load", 120.0, 30.0, -0.5)
    assert FaultSet([parse_fault("load@5")]).active("load", 6.0) == -0.5  # default -0.5 V
    with pytest.raises(UsageError, match="value"):
        parse_fault("load@5=nan")


def test_profile_loads_become_load_windows() -> None:
    faults = FaultSet((), (), (LoadStep(10.0, 5.0, -0.3), LoadStep(12.0, None, 0.1)))
    assert faults.active("load", 9.99) is None
    assert faults.active("load", 11.0) == -0.3
    assert faults.active("load", 13.0) == pytest.approx(-0.2)
    assert faults.active("load", 1e6) == 0.1


def test_a_load_in_the_virtual_tank_is_recovered_by_the_integral() -> None:
    # PI at 40 %: the −0.5 V load makes the pump work 0.5 V harder in steady state.
    gains = dataclasses.replace(BASE, pid=PidGains(kp=3.0, ki=0.2, kd=0.0))
    profile = Profile(
        name="load40",
        duration_s=700.0,
        setpoints=(SetpointChange(0.0, 40.0),),
        loads=(LoadStep(300.0, None, -0.5),),
    )
    run = simulate(sim_plan(controller="pid", gains=gains, profile=profile))
    t, u, level = run.samples["t_s"], run.samples["u_v"], run.samples["level_pct"]
    before = u[(t > 250) & (t < 300)].mean()
    after = u[(t > 650)].mean()
    assert after - before == pytest.approx(0.5, abs=0.02)
    dip = level[(t > 300) & (t < 400)].min()
    assert dip < 39.0  # the load moved the water, not just the reading
    assert abs(level[t > 650].mean() - 40.0) < 0.1


def test_the_fault_flag_schedules_a_load_like_the_profile() -> None:
    profile = Profile(name="p", duration_s=400.0, setpoints=(SetpointChange(0.0, 40.0),))
    by_flag = simulate(
        sim_plan(profile=profile, faults=(FaultSpec(kind="load", t_s=200.0, value=-0.5),))
    )
    loaded = dataclasses.replace(profile, loads=(LoadStep(200.0, None, -0.5),))
    by_profile = simulate(sim_plan(profile=loaded))
    assert np.array_equal(by_flag.samples["u_v"], by_profile.samples["u_v"])
    plain = simulate(sim_plan(profile=profile))
    assert not np.array_equal(plain.samples["u_v"], by_profile.samples["u_v"])


def test_analyze_counts_loads_among_the_disturbances() -> None:
    from tankctl.analysis.steps import disturbances_from_config

    config = {
        "profile": {
            "disturbances": [{"t_s": 800, "duration_s": 10, "level_pct": 1.2}],
            "loads": [{"t_s": 1000, "duration_s": None, "u_v": -0.5}],
        },
        "effective": {"faults": [{"kind": "load", "t_s": 50.0, "duration_s": 5.0}]},
    }
    assert disturbances_from_config(config) == [(50.0, 5.0), (800.0, 10.0), (1000.0, math.inf)]


# --- the judge (what the tuner and docs/control.md measure) ------------------------------


def _result(level_v: np.ndarray, target_v: np.ndarray, u_v: np.ndarray) -> object:
    from tankctl.batch.sim import BatchResult

    n = level_v.size
    return BatchResult(
        t_s=np.arange(n) * 0.1,
        target_v=target_v,
        columns={"u_v": u_v[None, :], "level_v": level_v[None, :]},
        plant_index=np.zeros(1, dtype=int),
        gain_index=np.zeros(1, dtype=int),
        seed=np.ones(1, dtype=int),
        tripped=np.zeros(1, dtype=bool),
        unmodelled=np.zeros(1, dtype=bool),
        period_s=0.1,
        limits=(0.0, 5.0),
        shape=(1, 1, 1),
    )


def test_judge_on_a_known_response() -> None:
    from tankctl.batch.judge import judge

    n = 3001  # 300 s
    t = np.arange(n) * 0.1
    target = np.full(n, 2.0)
    # Rises linearly to 2.2 V (10 % overshoot of the 2 V step) by 20 s, holds 5 s, back
    # to 2 V at 45 s.
    level = np.interp(t, [0.0, 20.0, 25.0, 45.0, 300.0], [0.0, 2.2, 2.2, 2.0, 2.0])
    level[t >= 200.0] -= 0.1  # a load at 200 s drops it 2 % of span ...
    level[t >= 230.0] += 0.095  # ... back to within 0.1 % (0.005 V) at 230 s
    u = np.where(t < 100.0, 5.0, 3.0)
    res = _result(level, target, u)
    m = judge(res, load_starts_s=[200.0])  # type: ignore[arg-type]
    assert m["ov0_pct"][0] == pytest.approx(10.0, abs=0.05)
    # Into ±0.04 V: the descent from 2.2 V crosses 2.04 V at 41 s (smoothing ±0.5 s).
    assert m["ts0_s"][0] == pytest.approx(41.0, abs=0.6)
    assert m["rec0_s"][0] == pytest.approx(30.0, abs=0.6)
    assert m["tv_per_s"][0] == pytest.approx(2.0 / 300.0)
    iae = np.sum(np.abs(target - level)) * 0.1
    assert m["iae_target"][0] == pytest.approx(iae)
    # Last 200 s: 2.0 V, then the load's 1.9 V: half of 0.1 V = 1 % of span.
    assert m["cycle_pct"][0] == pytest.approx(1.0, abs=1e-9)


# --- The reference model and the level filter (laws/reference.py, laws/levelfilter.py) ---

EQ29 = {"reference_gain": 0.64, "reference_tau_s": 35.0, "reference_dead_time_s": 4.0}


def test_the_reference_model_bangs_then_settles_without_overshoot() -> None:
    from tankctl.laws.reference import ReferenceModel

    ref = ReferenceModel(
        gain=0.64,
        tau_s=35.0,
        dead_time_s=4.0,
        lag_s=2.0,
        u_min_v=0.0,
        u_max_v=5.0,
        derivative_tau_s=1.0,
    )
    r, dt = 2.0, 0.1
    u, y_ref = [], []
    for _ in range(2000):
        now = ref.now(r, 0.0, dt)
        assert ref.now(r, 0.0, dt) is now  # asked twice in a cycle: the same answer
        u.append(now.u_ff_v)
        y_ref.append(now.r_v)
        ref.advance(dt)
    u_a, y_a = np.array(u), np.array(y_ref)
    # Full pump first, then the model's steady input r/K; the reference never overshoots.
    assert u_a[0] == 5.0 and u_a[-1] == pytest.approx(r / 0.64, rel=1e-6)
    assert y_a.max() <= r + 1e-9 and y_a[-1] == pytest.approx(r, abs=1e-6)
    # y_ref is the model's output 40 periods (4 s) ago: flat at the start for 40 cycles.
    assert np.all(y_a[:41] == 0.0) and y_a[41] > 0.0
    # Reaches 98 % of r within the time-optimal rise (34 s at 5 V) + the dead time + 4λ.
    assert np.argmax(y_a >= 0.98 * r) * dt < 34.0 + 4.0 + 8.0


def test_with_a_reference_on_the_models_own_plant_feedback_stays_near_zero() -> None:
    from tankctl.config import FopdtPlant

    # The default set's feedback (the equivalent control's A, B terms almost off: the
    # reference feeds the steady input forward itself).
    default = load_gains("default")[0]
    assert default.ntsmc is not None
    gains = dataclasses.replace(
        default,
        ntsmc=dataclasses.replace(
            default.ntsmc,
            **EQ29,
            reference_lag_s=2.0,
            reference_weight=1.0,
            reference_headroom_v=0.0,
            setpoint_weight=1.0,
        ),
    )
    plant = FopdtPlant(gain=0.64, tau_s=35.0, dead_time_s=4.0)
    prof = Profile(name="step", duration_s=300.0, setpoints=(SetpointChange(0.0, 40.0),))
    run = simulate(sim_plan(controller="ntsmc", gains=gains, profile=prof, plant=plant))
    level = run.samples["level_pct"]
    assert level.max() < 40.0 + 0.5  # no overshoot beyond noise
    t = run.samples["t_s"]
    assert np.abs(level[t > 60.0] - 40.0).max() < 0.5  # settled within a minute
    # The output is the feedforward: full pump for the time-optimal rise, then r/K.
    u = run.samples["u_v"]
    assert np.all(u[(t > 0.5) & (t < 30.0)] > 4.9)
    assert np.abs(u[t > 100.0] - 2.0 / 0.64).max() < 0.1
    without = dataclasses.replace(
        default, ntsmc=dataclasses.replace(default.ntsmc, reference_gain=0.0)
    )
    plain = simulate(sim_plan(controller="ntsmc", gains=without, profile=prof, plant=plant))
    late = plain.samples["t_s"] > 60.0
    assert np.abs(plain.samples["level_pct"][late] - 40.0).max() > 0.5  # slower without


def test_a_reference_gain_without_a_time_constant_is_refused() -> None:
    from tankctl.core.errors import ConfigError

    with pytest.raises(ConfigError, match="reference_tau_s"):
        make_law("ntsmc", with_ntsmc(reference_gain=0.64), LIMITS)


def test_the_level_filter_is_a_first_order_lag_on_theta_and_its_derivative() -> None:
    from tankctl.laws.levelfilter import LevelFilter

    f = LevelFilter(2.0)
    assert f.peek(0.0, 0.0, 1.0, 0.0, 0.1) == (0.0, 0.0, 1.0, 0.0)  # starts at the sample
    f.commit()
    out = (0.0, 0.0, 0.0, 0.0)
    for _ in range(20):  # a unit step held for 2 s = one τ
        out = f.peek(1.0, 1.0, 1.0, 0.0, 0.1)
        assert f.peek(1.0, 1.0, 1.0, 0.0, 0.1) == out  # peek does not move it
        f.commit()
    assert out[0] == pytest.approx(1.0 - math.exp(-1.0), rel=1e-9)
    assert out[1] == pytest.approx(1.0 - math.exp(-1.0), rel=1e-9)
    assert out[2] == 1.0


def test_the_level_filter_cuts_the_pump_wiggle_from_sensor_noise() -> None:
    prof = Profile(name="hold", duration_s=400.0, setpoints=(SetpointChange(0.0, 40.0),))
    default = load_gains("default")[0]
    assert default.ntsmc is not None
    unfiltered = dataclasses.replace(
        default, ntsmc=dataclasses.replace(default.ntsmc, level_tau_s=0.0)
    )
    plain = simulate(sim_plan(controller="ntsmc", gains=unfiltered, profile=prof))
    filtered_gains = dataclasses.replace(
        default, ntsmc=dataclasses.replace(default.ntsmc, level_tau_s=1.0)
    )
    filtered = simulate(sim_plan(controller="ntsmc", gains=filtered_gains, profile=prof))

    def tv(run: object) -> float:
        s = run.samples  # type: ignore[attr-defined]
        late = s["t_s"] > 200.0
        return float(np.sum(np.abs(np.diff(s["u_v"][late]))))

    assert tv(filtered) < 0.5 * tv(plain)


def test_the_formula_path_puts_the_model_into_the_reference() -> None:
    from tankctl.analysis.identify import Fopdt
    from tankctl.analysis.model_gains import from_model

    base = with_ntsmc(**EQ29, level_tau_s=1.0, reference_lag_s=4.0)
    model = Fopdt(gain=0.5, tau_s=50.0, dead_time_s=8.0)
    out = from_model(base, model, name="m", source="m.yaml")
    assert out.ntsmc is not None
    g = out.ntsmc
    assert (g.reference_gain, g.reference_tau_s, g.reference_dead_time_s) == (0.5, 50.0, 8.0)
    sigma = 8.0 / 4.0  # L / L_base of the 'tuned' set's law model (4 s)
    assert g.level_tau_s == pytest.approx(1.0 * sigma, rel=0.02)
    assert g.reference_lag_s == pytest.approx(4.0 * sigma, rel=0.02)


def test_the_reference_gain_adapts_to_a_stronger_plant_at_the_next_step() -> None:
    from tankctl.config import FopdtPlant
    from tankctl.laws.ntsmc import Ntsmc

    default = load_gains("default")[0]
    assert default.ntsmc is not None
    plant = FopdtPlant(gain=0.85, tau_s=25.0, dead_time_s=8.0)  # model: 0.64, 35 s, 4 s
    prof = Profile(
        name="three steps",
        duration_s=750.0,
        setpoints=(
            SetpointChange(0.0, 30.0),
            SetpointChange(250.0, 40.0),
            SetpointChange(500.0, 50.0),
        ),
    )
    overshoot = {}
    for gain_range in (1.0, 1.5):
        gains = dataclasses.replace(
            default,
            ntsmc=dataclasses.replace(
                default.ntsmc, reference_gain_range=gain_range, reference_lag_s=12.0
            ),
        )
        plan = sim_plan(controller="ntsmc", gains=gains, profile=prof, plant=plant)
        run = simulate(plan)
        s = run.samples
        third = s["t_s"] >= 500.0
        overshoot[gain_range] = float(s["level_pct"][third].max()) - 50.0
        law = make_law("ntsmc", gains, LIMITS)
        assert isinstance(law, Ntsmc) and law.reference is not None
    # Without adaptation the model's K stays 0.64; with it the step at 500 s is fed
    # forward with the slope of the increment 30 -> 40 % (K ≈ 0.85): less overshoot.
    assert overshoot[1.5] < 0.8 * overshoot[1.0]  # 3.7 -> 2.7 % (the dead time is 2x too)
    assert overshoot[1.0] > 1.0  # the case is a real one


def _settle(ref: object, r_v: float, u_v: float, level_v: float, seconds: float) -> None:
    from tankctl.laws.reference import ReferenceModel

    assert isinstance(ref, ReferenceModel)
    for _ in range(round(seconds / 0.1)):
        ref.now(r_v, level_v, 0.1)
        ref.observe(u_v, level_v, 0.1)
        ref.advance(0.1)


def test_the_schedule_learns_the_offset_then_the_local_slope_from_increments() -> None:
    from tankctl.laws.reference import ReferenceModel

    # A pump with a 0.8 V dead zone on a linear tank: level = 0.64·5/4.2·(u − 0.8).
    slope, dz = 0.64 * 5.0 / 4.2, 0.8

    def u_for(level_v: float) -> float:
        return dz + level_v / slope

    ref = ReferenceModel(
        gain=0.64, tau_s=35.0, dead_time_s=4.0, lag_s=10.0, u_min_v=0.0, u_max_v=5.0,
        derivative_tau_s=1.0, gain_range=1.5,
    )  # fmt: skip
    _settle(ref, 1.25, u_for(1.25), 1.25, 50.0)  # held 50 s < 1.5·T: not yet a point
    ref.now(1.75, 1.25, 0.1)
    assert (ref.k, ref.u0) == (0.64, 0.0)
    ref.advance(0.1)
    _settle(ref, 1.75, u_for(1.75), 1.75, 120.0)
    ref.now(2.75, 1.75, 0.1)  # one point: the line to the model's zero point (u0 = 0)
    assert ref.k == pytest.approx(1.75 / u_for(1.75), rel=1e-9)
    assert ref.u0 == pytest.approx(0.0, abs=1e-9)
    ref.advance(0.1)
    _settle(ref, 2.75, u_for(2.75), 2.75, 120.0)
    ref.now(3.0, 2.75, 0.1)  # two points: the slope of the increment, not the secant
    assert ref.k == pytest.approx(slope, rel=1e-9)
    assert ref.u0 == pytest.approx(dz, rel=1e-9)
    secant = 2.75 / u_for(2.75)
    assert abs(ref.k - secant) > 0.1


def test_the_schedule_interpolates_clips_and_replaces_points() -> None:
    from tankctl.laws.reference import add_point, schedule_line

    points: list[tuple[float, float, int]] = []
    for order, (u, y) in enumerate([(2.0, 1.0), (3.0, 1.5), (4.0, 2.5)], start=1):
        add_point(points, u, y, order)
    line = {"gain": 0.64, "offset_v": 0.0, "gain_range": 2.0}
    k, u0 = schedule_line(points, 1.2, **line)  # between the first two
    assert k == pytest.approx(0.5) and u0 + 1.0 / k == pytest.approx(2.0)
    k, u0 = schedule_line(points, 3.5, **line)  # beyond: the last two, through the last
    assert k == pytest.approx(1.0) and u0 + 2.5 / k == pytest.approx(4.0)
    k, _ = schedule_line(points, 2.0, **{**line, "gain_range": 1.25})
    assert k == pytest.approx(0.8)  # slope 1.0 clipped to 0.64·1.25
    add_point(points, 3.6, 1.52, 4)  # the valve changed: the new point replaces the old
    assert sorted(p[:2] for p in points) == [(2.0, 1.0), (3.6, 1.52), (4.0, 2.5)]
    for order in range(5, 12):
        add_point(points, 1.0 + order, 0.3 * order, order)
    assert len(points) == 6 and min(p[2] for p in points) == 6
