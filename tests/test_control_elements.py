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
