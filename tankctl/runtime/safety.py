"""Safety checks run every cycle between the read and the law (docs/safety.md).

A reading gets one verdict:

- OK: the law may use it;
- HOLD: the signal is bad but not for long enough to trip (NE43 persistence);
  the law is not fed and the output is held;
- TRIP: latch TRIPPED, output 0 V until the cause clears and the operator acknowledges;
- FATAL: the rig itself failed (read error): stop the run, exit 1.

Checks, all configured in the rig file (``validation`` and ``alarms``):

- NAMUR NE43: below 3.6 mA or above 21 mA for ``persistence_s`` trips; NaN trips at once.
- Stuck value (``stuck_s`` > 0): the same AI value, bit for bit, for ``stuck_s`` trips.
  A live transmitter read by a 12-bit ADC flickers by an LSB; a frozen one does not.
- No response (``no_response_s`` > 0): the pump is commanded enough to raise the
  level even if the plant gain were only ``no_response_gain``, yet after
  ``no_response_s`` the level is ``no_response_drop_pct`` below its highest
  value since: the pump is not delivering (failed pump, VFD fault, closed valve).
- Level alarms HH/H/L/LL with deadband and on-delay; HH trips the pump.

Every transition is one event, produced once (never once per cycle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

from tankctl.config import Alarms, RigConfig
from tankctl.core.ondelay import EPS_S, OnDelay
from tankctl.core.units import pct_to_v, v_to_ma, v_to_pct
from tankctl.hal import Reading, Status

_EPS_S = EPS_S
"""Times are sums of periods: 10.3 − 9.8 must count as 0.5 s (the alarms' on-delay
rule, tankctl/core/ondelay.py, uses the same)."""


class Verdict(IntEnum):
    OK = 0
    HOLD = 1
    TRIP = 2
    FATAL = 3


_OK = (Verdict.OK, "")


@dataclass
class _Alarm:
    name: str
    limit_pct: float
    high: bool
    delay: OnDelay
    """The on-delay (one rule with the batch's HH trip: tankctl/core/ondelay.py)."""
    active: bool = False


SafetyEvent = tuple[str, str, dict[str, Any]]
"""(kind, message, details) for the log."""


class SafetyMonitor:
    def __init__(self, rig: RigConfig):
        self.alarms_cfg: Alarms = rig.alarms
        v = rig.validation
        self.persistence_s = v.persistence_s
        self.stuck_s = v.stuck_s
        self.no_response_s = v.no_response_s
        self.no_response_gain = v.no_response_gain
        self.no_response_drop_v = pct_to_v(v.no_response_drop_pct)
        a = rig.alarms
        self.alarms = [
            _Alarm("HH", a.hh_pct, True, OnDelay(a.delay_s)),
            _Alarm("H", a.h_pct, True, OnDelay(a.delay_s)),
            _Alarm("L", a.l_pct, False, OnDelay(a.delay_s)),
            _Alarm("LL", a.ll_pct, False, OnDelay(a.delay_s)),
        ]
        self._low_pct = a.l_pct
        self._high_pct = a.h_pct
        self._idle = True
        """No alarm active or waiting out its delay: the alarm scan can be skipped."""
        self.events: list[SafetyEvent] = []
        """Produced by the last checks; the loop drains it."""
        self.sensor_fault = False
        """An NE43 or NaN fault was declared and the signal has not come back yet."""
        self._bad_since: float | None = None
        self._stuck = False
        self._stuck_value: float | None = None
        self._stuck_since = 0.0
        self._armed_since: float | None = None
        self._peak_v = 0.0

    def _emit(self, kind: str, message: str, **details: Any) -> None:
        self.events.append((kind, message, details))

    # --- per cycle ---------------------------------------------------------------------------

    def check(self, reading: Reading, t_s: float, u_v: float = 0.0) -> tuple[Verdict, str]:
        """``u_v``: the output applied since the last cycle (what the level responds to)."""
        if reading.status == Status.READ_ERROR:
            return Verdict.FATAL, f"read error: {reading.message or 'no detail'}"
        ai = reading.ai_raw_v
        if reading.status == Status.SENSOR_FAULT or not math.isfinite(reading.level_v):
            self._stuck_value = None
            self._armed_since = None
            return self._bad_signal(ai, t_s)
        if self._bad_since is not None or self.sensor_fault:
            self._signal_good()
        if self.stuck_s > 0.0 and self._check_stuck(ai, t_s):
            return Verdict.TRIP, "sensor stuck"
        level_pct = v_to_pct(reading.level_v)
        if self._idle and self._low_pct <= level_pct <= self._high_pct:
            verdict, why = _OK  # no alarm active or pending, and none can start
        else:
            verdict, why = self._check_alarms(level_pct, t_s)
        if self.no_response_s > 0.0 and self._check_response(reading.level_v, u_v, t_s):
            return Verdict.TRIP, "no response to the output (pump failure?)"
        return verdict, why

    def _signal_good(self) -> None:
        if self._bad_since is not None:
            self._bad_since = None
            if not self.sensor_fault:
                self._emit("fault", "sensor signal back inside the NE43 band", cause="ne43")
        if self.sensor_fault:
            self.sensor_fault = False
            self._emit(
                "fault", "sensor fault cleared (acknowledge to reset the trip)", cause="cleared"
            )

    def _bad_signal(self, ai: float, t_s: float) -> tuple[Verdict, str]:
        if not math.isfinite(ai):
            # Not a number cannot be a glitch to ride through: trip at once.
            if not self.sensor_fault:
                self._emit("fault", "sensor reading is not a number", cause="nan")
            self.sensor_fault = True
            return Verdict.TRIP, "sensor reading is not a number"
        current_ma = v_to_ma(ai)
        low = current_ma < 3.6
        what = "below 3.6 mA (open loop?)" if low else "above 21 mA (short or over-range?)"
        cause = "ne43_low" if low else "ne43_high"
        if self._bad_since is None:
            self._bad_since = t_s
            if not self.sensor_fault:
                self._emit(
                    "fault", f"sensor signal {current_ma:.2f} mA {what}", cause=cause, ai_v=ai
                )
        if t_s - self._bad_since >= self.persistence_s - _EPS_S:
            if not self.sensor_fault:
                self._emit(
                    "fault",
                    f"sensor fault: {current_ma:.2f} mA {what} for {self.persistence_s:g} s",
                    cause=cause,
                    ai_v=ai,
                )
            self.sensor_fault = True
            return Verdict.TRIP, f"sensor fault: {what}"
        return Verdict.HOLD, f"sensor signal {what}"

    def _check_stuck(self, ai: float, t_s: float) -> bool:
        if ai != self._stuck_value:
            self._stuck_value = ai
            self._stuck_since = t_s
            if self._stuck:
                self._stuck = False
                self._emit(
                    "fault",
                    "sensor value moves again (acknowledge to reset the trip)",
                    cause="stuck_cleared",
                )
            return False
        if not self._stuck and t_s - self._stuck_since >= self.stuck_s - _EPS_S:
            self._stuck = True
            self._emit(
                "fault",
                f"sensor stuck at {ai:.4f} V for {self.stuck_s:g} s",
                cause="stuck",
                ai_v=ai,
            )
        return self._stuck

    def _check_response(self, level_v: float, u_v: float, t_s: float) -> bool:
        """True in the one cycle a missing response is found (the runtime latches the trip)."""
        drop_v = self.no_response_drop_v
        if self.no_response_gain * u_v <= level_v + drop_v:
            self._armed_since = None  # this output need not raise the level: nothing to judge
            return False
        if self._armed_since is None:
            self._armed_since = t_s
            self._peak_v = level_v
            return False
        self._peak_v = max(self._peak_v, level_v)
        armed_s = t_s - self._armed_since
        fall_v = self._peak_v - level_v
        if armed_s < self.no_response_s - _EPS_S or fall_v < drop_v - 1e-9:
            return False
        self._armed_since = None
        self._emit(
            "fault",
            f"no response: output {u_v:.2f} V for {armed_s:.0f} s but the level fell "
            f"{v_to_pct(fall_v):.1f} % (pump failure?)",
            cause="no_response",
            u_v=u_v,
            fall_pct=v_to_pct(fall_v),
        )
        return True

    def _check_alarms(self, level_pct: float, t_s: float) -> tuple[Verdict, str]:
        band = self.alarms_cfg.deadband_pct
        for alarm in self.alarms:
            beyond = level_pct > alarm.limit_pct if alarm.high else level_pct < alarm.limit_pct
            if alarm.active:
                back = (
                    level_pct < alarm.limit_pct - band
                    if alarm.high
                    else level_pct > alarm.limit_pct + band
                )
                if back:
                    alarm.active = False
                    alarm.delay.reset()
                    self._emit(
                        "alarm",
                        f"{alarm.name} cleared at {level_pct:.1f} %",
                        alarm=alarm.name,
                        active=False,
                        level_pct=level_pct,
                    )
            elif alarm.delay.update(beyond, t_s):
                alarm.active = True
                side = "above" if alarm.high else "below"
                self._emit(
                    "alarm",
                    f"{alarm.name} level {level_pct:.1f} % {side} {alarm.limit_pct:g} %",
                    alarm=alarm.name,
                    active=True,
                    level_pct=level_pct,
                )
        self._idle = not any(a.active or a.delay.since_s is not None for a in self.alarms)
        if self.alarms[0].active:
            return Verdict.TRIP, f"HH level alarm ({self.alarms[0].limit_pct:g} %)"
        return _OK

    # --- operator -----------------------------------------------------------------------------

    def trip_cause(self) -> str | None:
        """What still prevents resetting a trip, or None."""
        if self.sensor_fault or self._bad_since is not None:
            return "the sensor signal is still bad"
        if self._stuck:
            return "the sensor value is still stuck"
        if self.alarms[0].active:
            return "the HH alarm is still active"
        return None

    def active_alarms(self) -> list[str]:
        return [a.name for a in self.alarms if a.active]

    def setpoint_refusal(self, setpoint_pct: float) -> str | None:
        reason = setpoint_refusal(setpoint_pct, self.alarms_cfg)
        return None if reason is None else f"setpoint {setpoint_pct:g} % is {reason}"


def setpoint_refusal(setpoint_pct: float, alarms: Alarms, where: str = "") -> str | None:
    """Why a setpoint may not be used (outside 0..100 %, above the H alarm), or None.

    The one check for every source: flags and profiles before the run, the operator during it.
    """
    if not math.isfinite(setpoint_pct) or not 0.0 <= setpoint_pct <= 100.0:
        return "outside 0..100 %"
    if setpoint_pct > alarms.h_pct:
        return f"above the H alarm{where} ({alarms.h_pct:g} %)"
    return None
