"""Each metric on hand-built signals with known answers (docs/experiments.md)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tankctl.analysis.metrics import (
    chattering,
    disturbance_metrics,
    error_indices,
    loop_timing,
    smooth,
    step_metrics,
)
from tankctl.analysis.steps import RunInfo, analyze, steps_from_column, steps_from_events, to_json

DT = 0.1


def first_order(t: np.ndarray, t0: float, y0: float, y1: float, tau: float) -> np.ndarray:
    x = np.maximum(t - t0, 0.0)
    return y0 + (y1 - y0) * (1.0 - np.exp(-x / tau))


def test_40_to_50_step_is_measured_from_40_not_from_0() -> None:
    # Piecewise linear: 40 → 55 over 100..110 s, back to 50 by 120 s, then flat.
    t = np.arange(0.0, 400.0, DT)
    y = np.interp(t, [0, 100, 110, 120, 400], [40, 40, 55, 50, 50])
    m = step_metrics(t, y, t_step_s=100.0, target_pct=50.0)
    assert m.level_at_step_pct == pytest.approx(40.0)
    assert m.size_pct == pytest.approx(10.0)
    # 10 % of the step is 41 % (t = 100.667), 90 % is 49 % (t = 106): from 40, not from 0.
    assert m.rise_time_s == pytest.approx(6.0 - 10.0 / 15.0, abs=1e-9)
    assert m.overshoot_pct == pytest.approx(50.0)  # 5 % past a 10 % step (from 0: 10 %)
    assert m.peak_pct == pytest.approx(55.0)
    # ±2 % of 10 % is ±0.2 %: entered on the way down at 50.2 %, t = 119.6 s.
    assert m.band_pct == pytest.approx(0.2)
    assert m.settling_time_s == pytest.approx(19.6, abs=1e-9)


def test_first_order_step_matches_the_analytic_times() -> None:
    tau = 20.0
    t = np.arange(0.0, 600.0, DT)
    y = first_order(t, 100.0, 40.0, 50.0, tau)
    m = step_metrics(t, y, t_step_s=100.0, target_pct=50.0)
    assert m.rise_time_s == pytest.approx(tau * math.log(9.0), abs=0.01)
    assert m.settling_time_s == pytest.approx(tau * math.log(50.0), abs=0.01)
    assert m.overshoot_pct == 0.0


def test_a_falling_step() -> None:
    t = np.arange(0.0, 600.0, DT)
    y = first_order(t, 50.0, 50.0, 40.0, 10.0)
    m = step_metrics(t, y, t_step_s=50.0, target_pct=40.0)
    assert m.size_pct == pytest.approx(-10.0)
    assert m.rise_time_s == pytest.approx(10.0 * math.log(9.0), abs=0.01)
    assert m.settling_time_s == pytest.approx(10.0 * math.log(50.0), abs=0.01)


def test_noise_on_the_signal_smoothed_and_raw() -> None:
    tau = 20.0
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 600.0, DT)
    clean = first_order(t, 100.0, 40.0, 50.0, tau)
    # Noise below the ±0.2 % band: the smoothed level gives the clean answer.
    noisy = clean + rng.normal(0.0, 0.05, t.size)
    m = step_metrics(t, noisy, t_step_s=100.0, target_pct=50.0, smooth_s=1.0)
    assert m.level_at_step_pct == pytest.approx(40.0, abs=0.05)
    assert m.rise_time_s == pytest.approx(tau * math.log(9.0), abs=0.5)
    assert m.settling_time_s == pytest.approx(tau * math.log(50.0), abs=3.0)
    # Noise as large as the band on raw samples: a sample leaves the band now and then,
    # so the step is not settled (reported as such), whereas smoothing recovers it.
    noisier = clean + rng.normal(0.0, 0.15, t.size)
    raw = step_metrics(t, noisier, t_step_s=100.0, target_pct=50.0, smooth_s=0.0)
    assert raw.settling_time_s is None or raw.settling_time_s > 150.0
    smoothed = step_metrics(t, noisier, t_step_s=100.0, target_pct=50.0, smooth_s=2.0)
    assert smoothed.settling_time_s == pytest.approx(tau * math.log(50.0), abs=5.0)


def test_smoothing_ignores_nan_and_keeps_the_length() -> None:
    t = np.arange(0.0, 10.0, DT)
    y = np.ones_like(t)
    y[50] = np.nan
    out = smooth(t, y, 1.0)
    assert out.shape == y.shape and np.all(out == 1.0)


def test_a_run_that_never_settles_is_reported_as_such() -> None:
    t = np.arange(0.0, 600.0, DT)
    # A limit cycle of ±2 % about the target: never inside ±0.8 % for good.
    y = np.where(t < 40.0, t, 40.0 + 2.0 * np.sin(2 * np.pi * t / 30.0))
    m = step_metrics(t, y, t_step_s=0.0, target_pct=40.0)
    assert m.settling_time_s is None
    assert m.rise_time_s is not None
    # An offset: settles, but to 39 %, outside ±0.8 % of 40 %.
    offset = first_order(t, 0.0, 0.0, 39.0, 10.0)
    m_off = step_metrics(t, offset, t_step_s=0.0, target_pct=40.0)
    assert m_off.settling_time_s is None and m_off.final_pct == pytest.approx(39.0, abs=0.01)
    # Never gets to 90 %: no rise time either.
    slow = first_order(t, 0.0, 0.0, 30.0, 10.0)
    m_slow = step_metrics(t, slow, t_step_s=0.0, target_pct=40.0)
    assert m_slow.rise_time_s is None and m_slow.settling_time_s is None
    # In the JSON for scripts it is null, not a number.
    samples = _samples(t, y, 40.0)
    doc = json.loads(to_json([analyze(samples, steps=[(0.0, 40.0)], info=RunInfo())]))
    assert doc["steps"][0]["settling_time_s"] is None


def test_settling_needs_the_hold_time_before_the_window_ends() -> None:
    t = np.arange(0.0, 200.0, DT)
    y = first_order(t, 0.0, 0.0, 40.0, 40.0)  # in the ±0.8 % band from 156 s
    # ... and the window ends at 199.9 s: 43.4 s in the band.
    assert step_metrics(t, y, t_step_s=0.0, target_pct=40.0, hold_s=45.0).settling_time_s is None
    m = step_metrics(t, y, t_step_s=0.0, target_pct=40.0, hold_s=40.0)
    assert m.settling_time_s == pytest.approx(40.0 * math.log(50.0), abs=0.01)


def test_disturbance_peak_deviation() -> None:
    t = np.arange(0.0, 1000.0, DT)
    bump = np.where((t >= 800.0) & (t < 810.0), 1.2 * (1 - np.exp(-(t - 800.0) / 2.0)), 0.0)
    decay = np.where(t >= 810.0, 1.2 * (1 - math.exp(-5.0)) * np.exp(-(t - 810.0) / 5.0), 0.0)
    level = 50.0 + bump + decay
    d = disturbance_metrics(
        t, level, np.full_like(t, 50.0), t_start_s=800.0, duration_s=10.0, before_from_s=700.0
    )
    assert d.peak_deviation_pct == pytest.approx(1.2 * (1 - math.exp(-5.0)), abs=1e-3)
    assert d.t_peak_s == pytest.approx(810.0, abs=0.11)
    assert d.before_pct == 0.0
    # A dip is signed.
    dip = disturbance_metrics(t, 100.0 - level, np.full_like(t, 50.0), t_start_s=800.0,
                              duration_s=10.0)  # fmt: skip
    assert dip.peak_deviation_pct == pytest.approx(-1.2 * (1 - math.exp(-5.0)), abs=1e-3)
    assert math.isnan(dip.before_pct)


def test_error_indices_in_volts_and_seconds() -> None:
    t = np.arange(0, 101) * DT  # 0..10 s, 101 samples, 10 s held
    e = np.full(t.size, 0.5)
    idx = error_indices(t, e)
    assert idx.iae_v_s == pytest.approx(5.0)
    assert idx.ise_v2_s == pytest.approx(2.5)
    assert idx.mse_v2 == pytest.approx(0.25)
    assert idx.duration_s == pytest.approx(10.0)
    e[10:20] = np.nan  # a sensor fault: left out, with its hold time
    e[50:] = -0.5
    idx = error_indices(t, e)
    assert idx.iae_v_s == pytest.approx(4.5) and idx.samples == 91


def test_chattering_indices() -> None:
    t = np.arange(0.0, 600.0, DT)
    square = np.where((np.floor(t) % 2) == 0, 4.0, 2.0)  # toggles every second, 2 V each
    u = np.where(t < 25.8 - 1e-9, 5.0, square)
    u[(t >= 400.0) & (t < 410.0)] = 0.0
    c = chattering(t, u, window_s=(500.0, 600.0))
    assert c.amplitude_v == pytest.approx(1.0)
    assert c.centre_v == pytest.approx(3.0)
    assert c.window_tv_v_per_s == pytest.approx(2.0, rel=0.02)
    assert c.initial_at_max_s == pytest.approx(25.8, abs=1e-6)
    assert c.initial_at_max_from_s == 0.0
    assert c.at_max_s == pytest.approx(25.8, abs=1e-6)
    assert c.at_min_s == pytest.approx(10.0, abs=1e-6)
    never = chattering(t, np.full_like(t, 3.0), window_s=(500.0, 600.0))
    assert never.initial_at_max_s is None and never.amplitude_v == 0.0 and never.tv_v_per_s == 0


def test_loop_timing_counts_k_gaps() -> None:
    k = np.array([0, 1, 2, 5, 6, 10])
    lat = np.array([10.0, 20.0, 30.0, 40.0, 50.0, 1000.0])
    tm = loop_timing(k, lat, lat, lat)
    assert tm.misses == 2 + 3
    assert tm.lateness_us.max == 1000.0 and tm.lateness_us.p50 == pytest.approx(35.0)


def _samples(t: np.ndarray, level: np.ndarray, sp: float | np.ndarray) -> dict[str, np.ndarray]:
    setpoint = np.broadcast_to(np.asarray(sp, dtype=float), t.shape).copy()
    return {
        "t_s": t,
        "k": np.arange(t.size),
        "level_pct": level,
        "setpoint_pct": setpoint,
        "e_v": (setpoint - level) / 20.0,
        "u_v": np.full(t.size, 3.0),
        "lateness_us": np.zeros(t.size),
        "cycle_us": np.zeros(t.size),
        "law_us": np.zeros(t.size),
    }


def test_a_protocol_run_steps_windows_and_disturbance() -> None:
    t = np.arange(0.0, 1000.0 + DT / 2, DT)
    level = first_order(t, 0.0, 0.0, 40.0, 10.0)
    level = np.where(t >= 600.0, first_order(t, 600.0, level[5999], 50.0, 10.0), level)
    bump = (t >= 800.0) & (t < 810.0)
    level = level + np.where(bump, 1.2, 0.0)
    sp = np.where(t < 600.0, 40.0, 50.0)
    samples = _samples(t, level, sp)
    steps = steps_from_column(t, sp)
    assert steps == [(0.0, 40.0), (600.0, 50.0)]
    m = analyze(samples, steps=steps, disturbances=[(800.0, 10.0)])
    first, second = m.steps
    assert first.end_s == pytest.approx(599.9) and second.end_s == pytest.approx(799.9)
    assert second.level_at_step_pct == pytest.approx(40.0, abs=1e-6)
    assert second.rise_time_s == pytest.approx(10.0 * math.log(9.0), abs=0.05)
    assert m.disturbances[0].peak_deviation_pct == pytest.approx(1.2, abs=0.01)
    assert (m.chattering.window_start_s, m.chattering.window_end_s) == (500.0, 600.0)
    assert m.errors.duration_s == pytest.approx(1000.0)


def test_steps_from_events_drop_repeats_and_refusals() -> None:
    events = [
        {"t_s": 0.0, "kind": "setpoint", "details": {"old": 40.0, "new": 40.0}},
        {"t_s": 5.0, "kind": "operator", "details": {"value": 95.0}},  # refused: not a step
        {"t_s": 600.0, "kind": "setpoint", "details": {"old": 40.0, "new": 50.0}},
        {"t_s": 700.0, "kind": "setpoint", "details": {"old": 50.0, "new": 50.0}},
    ]
    assert steps_from_events(events) == [(0.0, 40.0), (600.0, 50.0)]


def test_sensor_fault_samples_are_left_out() -> None:
    """An open-wire glitch reads −25 %: it is not the level, so it moves no metric."""
    t = np.arange(0.0, 600.0, DT)
    level = first_order(t, 0.0, 0.0, 40.0, 10.0)
    clean = analyze(_samples(t, level, 40.0), steps=[(0.0, 40.0)])
    glitch = _samples(t, level.copy(), 40.0)
    glitch["level_pct"][4000:4003] = -25.0
    glitch["e_v"][4000:4003] = 65.0 / 20.0
    glitch["status"] = np.where((t >= 400.0) & (t < 400.3), "SENSOR_FAULT", "OK").astype(object)
    faulty = analyze(glitch, steps=[(0.0, 40.0)])
    assert faulty.steps[0].settling_time_s == pytest.approx(clean.steps[0].settling_time_s)
    assert faulty.steps[0].overshoot_pct == clean.steps[0].overshoot_pct == 0.0
    assert faulty.errors.iae_v_s == pytest.approx(clean.errors.iae_v_s, abs=0.01)
    assert any("sensor fault" in n for n in faulty.notes)
