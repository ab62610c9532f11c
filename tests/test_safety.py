"""Every transition of the safety checks, each with its one event (docs/safety.md)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import pytest

from tankctl.config import Alarms, RigConfig, Validation
from tankctl.core.units import ma_to_v, pct_to_v
from tankctl.hal import Reading, Status
from tankctl.hal.scaling import to_reading
from tankctl.runtime.safety import SafetyMonitor, Verdict

PERIOD_S = 0.1


def monitor(**validation: Any) -> SafetyMonitor:
    alarms = validation.pop("alarms", Alarms())
    validation.setdefault("no_response_s", 0.0)
    return SafetyMonitor(RigConfig(validation=Validation(**validation), alarms=alarms))


def level(pct: float) -> Reading:
    return to_reading(pct_to_v(pct), RigConfig().scaling)


def ai(volts: float) -> Reading:
    return to_reading(volts, RigConfig().scaling)


def feed(
    m: SafetyMonitor, readings: Iterable[Reading], t0_s: float = 0.0, u_v: float = 0.0
) -> list[tuple[float, Verdict, list[tuple[str, str, dict[str, Any]]]]]:
    """Check each reading one period apart; (t, verdict, events of that cycle)."""
    out = []
    for i, r in enumerate(readings):
        t = t0_s + i * PERIOD_S
        verdict, _ = m.check(r, t, u_v)
        out.append((t, verdict, list(m.events)))
        m.events.clear()
    return out


def events_of(trace: list[Any]) -> list[tuple[float, str, str, dict[str, Any]]]:
    return [(t, k, msg, d) for t, _, evs in trace for k, msg, d in evs]


# --- NAMUR NE43 -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("current_ma", "cause"), [(0.0, "ne43_low"), (3.5, "ne43_low"), (22.0, "ne43_high")]
)
def test_ne43_holds_then_trips_after_persistence_then_clears(current_ma: float, cause: str) -> None:
    m = monitor(persistence_s=0.5)
    bad = [ai(ma_to_v(current_ma))] * 10
    trace = feed(m, [level(40.0)] * 5 + bad + [level(40.0)] * 3)
    verdicts = [v for _, v, _ in trace]
    assert verdicts[:5] == [Verdict.OK] * 5
    assert verdicts[5:10] == [Verdict.HOLD] * 5  # 0.0 .. 0.4 s of bad signal
    assert verdicts[10:15] == [Verdict.TRIP] * 5  # from 0.5 s
    assert verdicts[15:] == [Verdict.OK] * 3
    ev = events_of(trace)
    assert [(round(t, 1), d["cause"]) for t, _, _, d in ev] == [
        (0.5, cause),  # first bad sample
        (1.0, cause),  # persistence reached: the trip
        (1.5, "cleared"),  # signal back
    ]
    assert m.trip_cause() is None


def test_ne43_glitch_shorter_than_persistence_rides_through() -> None:
    m = monitor(persistence_s=0.5)
    trace = feed(m, [level(40.0), ai(ma_to_v(0.0)), ai(ma_to_v(0.0)), level(40.0)])
    assert [v for _, v, _ in trace] == [Verdict.OK, Verdict.HOLD, Verdict.HOLD, Verdict.OK]
    assert [msg for _, _, msg, _ in events_of(trace)] == [
        "sensor signal 0.00 mA below 3.6 mA (open loop?)",
        "sensor signal back inside the NE43 band",
    ]


def test_ne43_band_edges() -> None:
    m = monitor(persistence_s=0.0)
    assert feed(m, [ai(ma_to_v(3.61))])[0][1] == Verdict.OK
    assert feed(m, [ai(ma_to_v(20.99))])[0][1] == Verdict.OK
    assert feed(m, [ai(ma_to_v(3.59))])[0][1] == Verdict.TRIP  # persistence 0: at once


def test_trip_cause_blocks_acknowledge_while_the_signal_is_bad() -> None:
    m = monitor(persistence_s=0.5)
    feed(m, [ai(ma_to_v(0.0))] * 8)
    assert m.trip_cause() == "the sensor signal is still bad"
    feed(m, [level(40.0)], t0_s=1.0)
    assert m.trip_cause() is None


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_reading_trips_at_once_with_one_event(value: float) -> None:
    m = monitor(persistence_s=5.0)
    trace = feed(m, [level(40.0), ai(value), ai(value), ai(value), level(40.0)])
    assert [v for _, v, _ in trace] == [Verdict.OK] + [Verdict.TRIP] * 3 + [Verdict.OK]
    causes = [d["cause"] for _, _, _, d in events_of(trace)]
    if math.isnan(value):
        assert causes == ["nan", "cleared"]
    else:  # ±inf is a finite-looking fault current: outside the band, no persistence wait
        assert causes[-1] == "cleared"


def test_read_error_is_fatal() -> None:
    m = monitor()
    verdict, why = m.check(Reading(math.nan, math.nan, Status.READ_ERROR, "DAQ timeout"), 0.0)
    assert verdict == Verdict.FATAL and "DAQ timeout" in why


# --- stuck value ----------------------------------------------------------------------------


def test_stuck_value_trips_once_and_clears_once() -> None:
    m = monitor(stuck_s=1.0)
    same = [ai(2.0)] * 20
    trace = feed(m, [*same, ai(2.01), ai(2.0)])
    verdicts = [v for _, v, _ in trace]
    assert verdicts[:10] == [Verdict.OK] * 10  # 0.0 .. 0.9 s unchanged
    assert verdicts[10:20] == [Verdict.TRIP] * 10  # 1.0 s unchanged: stuck
    assert verdicts[20:] == [Verdict.OK, Verdict.OK]
    ev = events_of(trace)
    assert [(round(t, 1), d["cause"]) for t, _, _, d in ev] == [
        (1.0, "stuck"),
        (2.0, "stuck_cleared"),
    ]


def test_stuck_blocks_acknowledge_until_the_value_moves() -> None:
    m = monitor(stuck_s=1.0)
    feed(m, [ai(2.0)] * 15)
    assert m.trip_cause() == "the sensor value is still stuck"
    feed(m, [ai(2.005)], t0_s=1.5)
    assert m.trip_cause() is None


def test_stuck_detection_is_off_by_default() -> None:
    m = monitor()
    assert all(v == Verdict.OK for _, v, _ in feed(m, [ai(2.0)] * 200))


# --- alarms ---------------------------------------------------------------------------------

ALARMS = Alarms(hh_pct=90.0, h_pct=80.0, l_pct=5.0, ll_pct=2.0, deadband_pct=1.0, delay_s=2.0)


@pytest.mark.parametrize(
    ("name", "beyond_pct", "inside_band_pct", "clear_pct"),
    [
        ("HH", 91.0, 89.5, 88.9),
        ("H", 81.0, 79.5, 78.9),
        ("L", 4.0, 5.5, 6.1),
        ("LL", 1.0, 2.5, 3.1),
    ],
)
def test_alarm_on_delay_deadband_and_clear(
    name: str, beyond_pct: float, inside_band_pct: float, clear_pct: float
) -> None:
    m = monitor(alarms=ALARMS)
    readings = (
        [level(40.0)] * 2
        + [level(beyond_pct)] * 25  # 2.5 s beyond: raised at 2.0 s
        + [level(inside_band_pct)] * 10  # back inside the limit but within the deadband
        + [level(clear_pct)] * 2
    )
    trace = feed(m, readings)
    mine = [(round(t, 1), d["active"]) for t, k, _, d in events_of(trace) if d.get("alarm") == name]
    assert mine == [(2.2, True), (3.7, False)]
    hh = name == "HH"
    tripping = [v == Verdict.TRIP for _, v, _ in trace]
    assert any(tripping) == hh
    if hh:  # trips from the cycle the alarm is raised until it clears
        first = tripping.index(True)
        assert round(trace[first][0], 1) == 2.2
        assert m.trip_cause() is None  # cleared at the end


def test_alarm_shorter_than_its_delay_is_never_raised() -> None:
    m = monitor(alarms=ALARMS)
    trace = feed(m, [level(85.0)] * 19 + [level(40.0)] * 30)  # 1.9 s above H
    assert not [e for e in events_of(trace) if e[1] == "alarm"]


def test_hh_blocks_acknowledge_while_active() -> None:
    m = monitor(alarms=ALARMS)
    feed(m, [level(95.0)] * 30)
    assert m.trip_cause() == "the HH alarm is still active"
    assert m.active_alarms() == ["HH", "H"]


def test_setpoint_refusals() -> None:
    m = monitor(alarms=ALARMS)
    assert m.setpoint_refusal(80.0) is None
    assert "above the H alarm" in (m.setpoint_refusal(80.5) or "")
    assert "outside 0..100" in (m.setpoint_refusal(-1.0) or "")
    assert "outside 0..100" in (m.setpoint_refusal(math.nan) or "")


# --- no response (pump failure) -------------------------------------------------------------


def test_no_response_trips_when_the_level_falls_under_a_high_output() -> None:
    m = monitor(no_response_s=20.0, no_response_gain=0.32, no_response_drop_pct=2.0)
    # 5 V at gain 0.32 should hold 32 %: the level at 25 % must rise; it falls 0.1 %/s instead
    falling = [level(25.0 - 0.01 * i) for i in range(400)]
    trace = feed(m, falling, u_v=5.0)
    trips = [t for t, v, _ in trace if v == Verdict.TRIP]
    assert len(trips) == 1 and trips[0] == pytest.approx(20.0)  # after 20 s, 2 % below the peak
    (ev,) = events_of(trace)
    assert ev[3]["cause"] == "no_response" and "pump failure" in ev[2]


def test_no_response_is_quiet_when_the_level_rises_or_holds() -> None:
    m = monitor(no_response_s=20.0)
    rising = [level(10.0 + 0.05 * i) for i in range(600)]
    assert all(v == Verdict.OK for _, v, _ in feed(m, rising, u_v=5.0))
    # 40 % at 3.1 V is the healthy steady state: 0.32·3.1 V is below the level, not armed
    steady = [level(40.0)] * 600
    assert all(v == Verdict.OK for _, v, _ in feed(m, steady, u_v=3.1))
    # an unreachable setpoint: 5 V and the level flat at 64 % (noise 0.1 %)
    flat = [level(64.0 + (0.1 if i % 2 else 0.0)) for i in range(600)]
    assert all(v == Verdict.OK for _, v, _ in feed(m, flat, u_v=5.0))


def test_no_response_needs_the_output_high_for_the_whole_window() -> None:
    m = monitor(no_response_s=20.0)
    falling = [level(25.0 - 0.01 * i) for i in range(400)]
    trace = []
    for i, r in enumerate(falling):  # the output drops to 0 V every 15 s: never 20 s armed
        u = 0.0 if i % 150 == 149 else 5.0
        trace.append(m.check(r, i * PERIOD_S, u)[0])
    assert Verdict.TRIP not in trace
