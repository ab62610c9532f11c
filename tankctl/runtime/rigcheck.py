"""``tankctl check``'s work, on any rig: read statistics, the output test, calibration.

The rig is opened (0 V), read ``n`` times on the given clock, optionally driven at a
small voltage for a few seconds, and always left at 0 V and closed. A real-time
clock paces the hardware; the virtual tank runs on a virtual clock, so ``check``
against the sim rig is instant and deterministic (it runs in CI).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from tankctl.core.errors import RigError
from tankctl.core.units import s_to_ns, v_to_ma, v_to_pct
from tankctl.hal import Reading, Rig, Status
from tankctl.hal.relay import relay_of
from tankctl.runtime.clock import Clock

MAX_TEST_V = 2.5
"""The output test is for small voltages: enough to see the pump turn, not to fill."""


@dataclass(frozen=True)
class ReadStats:
    n: int
    ok: int
    sensor_faults: int
    read_errors: int
    ai_mean_v: float
    ai_rms_noise_v: float
    ai_min_v: float
    ai_max_v: float
    level_mean_pct: float
    read_us_max: float
    first_error: str = ""

    @property
    def status(self) -> str:
        if self.read_errors:
            return "READ_ERROR"
        if self.sensor_faults:
            return "SENSOR_FAULT"
        return "OK"

    def ne43_line(self) -> str:
        if self.read_errors:
            return f"NE43: not judged, {self.read_errors} of {self.n} reads failed"
        if not self.sensor_faults:
            return f"NE43: OK ({self.ok} of {self.n} inside 3.6-21 mA)"
        worst = self.ai_min_v if v_to_ma(self.ai_min_v) < 3.6 else self.ai_max_v
        what = "below 3.6 mA: broken loop?" if v_to_ma(worst) < 3.6 else "above 21 mA: short?"
        return (
            f"NE43: SENSOR FAULT ({self.sensor_faults} of {self.n} outside 3.6-21 mA; "
            f"{v_to_ma(worst):.2f} mA {what})"
        )


def measure(rig: Rig, clock: Clock, n: int, interval_s: float, start_ns: int = 0) -> ReadStats:
    """Read ``n`` times, ``interval_s`` apart on ``clock``; statistics of the AI volts."""
    import time

    period_ns = s_to_ns(interval_s)
    t0 = clock.now_ns()
    values: list[float] = []
    levels: list[float] = []
    counts = {Status.OK: 0, Status.SENSOR_FAULT: 0, Status.READ_ERROR: 0}
    first_error = ""
    read_us_max = 0.0
    for k in range(n):
        clock.sleep_until(t0 + k * period_ns)
        t = time.perf_counter_ns()
        r: Reading = rig.read(start_ns + k * period_ns)
        read_us_max = max(read_us_max, (time.perf_counter_ns() - t) / 1000.0)
        counts[r.status] += 1
        if r.status == Status.READ_ERROR:
            first_error = first_error or r.message
            continue
        if math.isfinite(r.ai_raw_v):
            values.append(r.ai_raw_v)
            levels.append(r.level_v)
    if values:
        mean = math.fsum(values) / len(values)
        rms = math.sqrt(math.fsum((v - mean) ** 2 for v in values) / len(values))
        lo, hi = min(values), max(values)
        level = v_to_pct(math.fsum(levels) / len(levels))
    else:
        mean = rms = lo = hi = level = math.nan
    return ReadStats(
        n=n,
        ok=counts[Status.OK],
        sensor_faults=counts[Status.SENSOR_FAULT],
        read_errors=counts[Status.READ_ERROR],
        ai_mean_v=mean,
        ai_rms_noise_v=rms,
        ai_min_v=lo,
        ai_max_v=hi,
        level_mean_pct=level,
        read_us_max=read_us_max,
        first_error=first_error,
    )


def output_test(
    rig: Rig,
    clock: Clock,
    u_v: float,
    hold_s: float,
    show: Callable[[str], None],
    *,
    interval_s: float = 0.1,
    show_every_s: float = 0.5,
    start_ns: int = 0,
) -> list[Reading]:
    """Hold ``u_v`` for ``hold_s`` seconds, reading and showing the level; then 0 V.

    The 0 V write is in a ``finally``: Ctrl-C (KeyboardInterrupt), a read error or a
    write error all end at 0 V before the exception goes on. A rig with a heartbeat relay
    gets one edge after each write, as in a run, so K1 enables the pump for the test
    (and a relay seen to drop ends the test at 0 V).
    """
    if not (math.isfinite(u_v) and 0.0 < u_v <= MAX_TEST_V):
        raise ValueError(f"output test voltage must be in (0, {MAX_TEST_V:g}] V, got {u_v:g}")
    period_ns = s_to_ns(interval_s)
    steps = max(1, round(hold_s / interval_s))
    every = max(1, round(show_every_s / interval_s))
    t0 = clock.now_ns()
    readings: list[Reading] = []
    relay = relay_of(rig)
    if relay is not None:
        relay.rearm()  # K1 has been idle since open: the first edge picks it up
    edge = relay.edge if relay is not None else _no_relay
    try:
        rig.write(u_v)
        if not edge():
            raise OutputTestAborted(relay.drop_detail() if relay else "")
        for k in range(1, steps + 1):
            clock.sleep_until(t0 + k * period_ns)
            r = rig.read(start_ns + k * period_ns)
            readings.append(r)
            if r.status == Status.READ_ERROR:
                raise OutputTestAborted(f"read failed during the output test: {r.message}")
            rig.write(u_v)
            if not edge():
                raise OutputTestAborted(relay.drop_detail() if relay else "")
            if k % every == 0 or k == steps:
                show(
                    f"    t={k * interval_s:5.1f} s  pump {u_v:.3f} V  level "
                    f"{v_to_pct(r.level_v):6.2f} %  AI {r.ai_raw_v:7.4f} V  {r.status.name}"
                )
    finally:
        rig.safe()
    return readings


def _no_relay() -> bool:
    return True


class OutputTestAborted(RigError):
    """A read failed while the pump was driven (the output went back to 0 V)."""
