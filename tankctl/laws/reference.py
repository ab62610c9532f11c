"""A model-following reference for a law: feedforward plus an achievable setpoint.

The law's own error dynamics cannot undo a dead time: fed a step, any feedback
law either rises slowly or overshoots. The reference model runs the plant's own
FOPDT model K·e^(−L·s)/(T·s + 1) (ZOH-exact) under a fast, saturating loop of
its own, with no noise and no dead time inside that loop:

    u_m = clamp((r + (T/λ)(r − y_m)) / K, u_min, u_max − headroom)
    y_m ← K·u_m + (y_m − K·u_m)·e^(−dt/T)

``u_m`` (the fastest input the model admits, within the clamp) is fed forward to
the pump, and the model's output one dead time ago, ``y_ref(t) = y_m(t − L)``, is
what the law regulates the measured level to. On the model the law's error stays
zero (the plant does exactly what the reference says); on the real plant the
law only corrects what the model got wrong. That is a two-degree-of-freedom
structure (model-following feedforward, Åström & Hägglund ch. 5), added to the
paper's laws, not part of them (docs/control.md).

The model is affine, y_ss = K·(u − u₀) (u₀ = ``offset_v``: the input below which the
model gives no level, e.g. a pump's dead zone), and with ``gain_range`` > 1 it is
scheduled over the operating range (``Schedule``): at each setpoint change that
follows a settled setpoint (held ≥ 1.5·T, the level within 2 % of it, the pump not
at a limit), the mean output and mean level over its last part are kept as a point
of the plant's static map. The model for the next setpoint r is the line through the
two known points around r (beyond them, the nearest two): its slope is the plant's
local gain Δlevel/Δoutput between settled setpoints, within [K/range, K·range], not
the secant through the origin (on a √h tank the local gain is about twice the
secant; with a dead zone the secant is far too low). With one point known, the
model's own zero-level point (u₀, 0) stands in for the second: with an identified
offset (a dead zone) that is the plant's; with u₀ = 0 it is the secant, which is
right for a linear plant through the origin whose gain is not the model's.
When the line's offset u₀ changes, ``handover_v`` says by how much: the law takes that
off its integral (which had been carrying it), so the feedforward and the integral
never hold the same offset twice. A change of slope is not handed over: the integral
keeps what it carries at the old setpoint (on a plant through the origin the line's
u₀ stays 0 and the schedule acts as the plain secant adaptation the default was tuned
with; handing the slope's share over too made its worst grid overshoot 27 % instead
of 20 %).

The reference derivative is the same first-order filtered difference as the
runtime's θ̇ (``runtime.controller.DerivativeFilter``), so ė = D(y_ref) − D(θ)
compares like with like.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

SETTLE_TAUS = 1.0
"""A setpoint is averaged once held this many model time constants (the step's own
transient is over by then on the plants the model is meant for)."""
POINT_TAUS = 1.5
"""... and becomes a point of the schedule once held this long."""
AVERAGE_TAU_FRACTION = 0.25
"""The averages' time constant over the settled part, as a fraction of T."""
SETTLED_BAND_V = 0.1
"""The mean level within this of the setpoint (2 % of span): the loop has settled."""
MERGE_V = 0.05
"""A new point within this level of a known one (1 % of span) replaces it."""
MAX_POINTS = 6
"""Points kept (the oldest goes first)."""
MIN_RISE_V = 0.05
"""Two points closer in level than this give no slope (1 % of span)."""


class Reference(NamedTuple):
    u_ff_v: float
    """The model's input this cycle (V), fed forward."""
    r_v: float
    """y_ref: the model's output one dead time ago (V), the law's setpoint."""
    r_dot: float
    """Filtered difference of y_ref (V/s), as the runtime filters θ̇."""


Point = tuple[float, float, int]
"""(mean output V, mean level V, order of arrival) of a settled setpoint."""


def add_point(points: list[Point], u_v: float, level_v: float, order: int) -> None:
    """Keep a settled point: it replaces one within ``MERGE_V`` of its level (the plant
    may have changed since), and the oldest goes beyond ``MAX_POINTS``."""
    points[:] = [p for p in points if abs(p[1] - level_v) >= MERGE_V]
    points.append((u_v, level_v, order))
    if len(points) > MAX_POINTS:
        points.remove(min(points, key=lambda p: p[2]))


def schedule_line(
    points: Sequence[Point], r_v: float, *, gain: float, offset_v: float, gain_range: float
) -> tuple[float, float]:
    """(K, u₀) of the affine model for setpoint ``r_v``: the line through the two known
    points around r (beyond them the nearest two), its slope within [K/range, K·range],
    through the one of them nearer r. With one point, the model's zero-level point
    (u₀, 0) is the other; with none, the model itself."""
    if not points:
        return gain, offset_v
    known = sorted((p[1], p[0]) for p in points)
    if len(known) == 1:  # one point: the model's own zero-level point is the other
        known.insert(0, (0.0, offset_v))
    i = 1
    while i < len(known) - 1 and known[i][0] < r_v:
        i += 1
    (y_a, u_a), (y_b, u_b) = known[i - 1], known[i]
    lo, hi = gain / gain_range, gain * gain_range
    rise, du = y_b - y_a, u_b - u_a
    if rise < MIN_RISE_V or du <= 0.0:
        k = gain
    else:
        k = rise / du
        k = lo if k < lo else (hi if k > hi else k)
    y_n, u_n = (y_a, u_a) if abs(r_v - y_a) < abs(r_v - y_b) else (y_b, u_b)
    return k, u_n - y_n / k


class Schedule:
    """The settled-point averages and the points of one run (``ReferenceModel`` and
    ``ReferenceArray`` share it: the event logic is the same code in both forms)."""

    def __init__(self, tau_s: float, dt_s: float, u_lo_v: float, u_hi_v: float):
        self.tau_s = tau_s
        self.a = 1.0 - math.exp(-dt_s / (AVERAGE_TAU_FRACTION * tau_s))
        self.u_lo_v, self.u_hi_v = u_lo_v, u_hi_v
        self.points: list[Point] = []
        self.order = 0
        self.r_last: float | None = None
        self.steady_s = 0.0
        self.u_avg = 0.0
        self.level_avg = 0.0

    def changed(self, r_v: float) -> bool:
        """Note this cycle's setpoint; True at a change (keep the settled point first)."""
        last = self.r_last
        self.r_last = r_v
        if last is None or r_v == last:
            return False
        if (
            self.steady_s >= POINT_TAUS * self.tau_s
            and abs(self.level_avg - last) <= SETTLED_BAND_V
            and self.u_lo_v + 0.05 < self.u_avg < self.u_hi_v - 0.05
        ):
            self.order += 1
            add_point(self.points, self.u_avg, self.level_avg, self.order)
        self.steady_s = 0.0
        return True

    def observe(self, u_v: float, level_v: float, dt_s: float) -> None:
        """This cycle's output and level: averaged once the setpoint is settled."""
        self.steady_s += dt_s
        if self.steady_s < SETTLE_TAUS * self.tau_s:
            return
        if self.steady_s - dt_s < SETTLE_TAUS * self.tau_s:
            self.u_avg, self.level_avg = u_v, level_v
            return
        a = self.a
        self.u_avg += a * (u_v - self.u_avg)
        self.level_avg += a * (level_v - self.level_avg)


class ReferenceModel:
    """The FOPDT reference of the module doc, stepped once per law update.

    :param gain: K (V/V); :param tau_s: T (s); :param dead_time_s: L (s);
    :param lag_s: λ, the reference loop's time constant once out of the clamp (s);
    :param u_min_v: lower clamp of u_m; :param u_max_v: upper clamp of u_m (the
        output limit less the headroom left to feedback);
    :param derivative_tau_s: τ of the filtered difference of y_ref.
    :param gain_range: > 1: the model is scheduled over the settled points of the run
        (``schedule_line``), its slope kept within [K/range, K·range]; 1: the model's
        own K and u₀ throughout.
    :param offset_v: u₀, the model's input at zero level (V).
    """

    def __init__(
        self,
        *,
        gain: float,
        tau_s: float,
        dead_time_s: float,
        lag_s: float,
        u_min_v: float,
        u_max_v: float,
        derivative_tau_s: float,
        gain_range: float = 1.0,
        offset_v: float = 0.0,
    ):
        self.gain = gain
        self.gain_range = gain_range
        self.offset_v = offset_v
        self.tau_s = tau_s
        self.dead_time_s = dead_time_s
        self.lag_s = lag_s
        self.u_min_v = u_min_v
        self.u_max_v = max(u_min_v, u_max_v)
        self.derivative_tau_s = derivative_tau_s
        self._now: Reference | None = None
        self.reset()

    def reset(self) -> None:
        """Forget the model: the next cycle starts it at rest at the measured level."""
        self.k = self.gain
        self.u0 = self.offset_v
        self.schedule: Schedule | None = None
        self.handover_v = 0.0
        """How much the new line raised the offset u₀ (V): the law hands that much of
        its integral over to the feedforward, or the two would carry the same offset
        twice (``Ntsmc.update``)."""
        self._line: deque[float] | None = None
        self._dt0 = 0.0
        self._y_ref_last = 0.0
        self._d = 0.0
        self._now = None

    def _start(self, level_v: float, dt_s: float) -> None:
        self._dt0 = dt_s
        self._decay = math.exp(-dt_s / self.tau_s)
        n_delay = max(0, round(self.dead_time_s / dt_s))
        # y_m(k − n_delay) … y_m(k): the oldest is this cycle's y_ref.
        self._line = deque([level_v] * (n_delay + 1), maxlen=n_delay + 1)
        self._y_ref_last = level_v
        self._d = 0.0
        self._first = True
        if self.gain_range > 1.0:
            self.schedule = Schedule(self.tau_s, dt_s, self.u_min_v, self.u_max_v)

    def now(self, r_v: float, level_v: float, dt_s: float) -> Reference:
        """This cycle's feedforward and reference (the same however often it is asked)."""
        if self._now is not None:
            return self._now
        if self._line is None:
            self._start(level_v, dt_s)
        assert self._line is not None
        y_m, y_ref = self._line[-1], self._line[0]
        if self._first:
            self._first = False  # the runtime's filter gives 0 on its first sample
        else:
            tau = self.derivative_tau_s
            self._d = (tau * self._d + y_ref - self._y_ref_last) / (tau + dt_s)
        self._y_ref_last = y_ref
        schedule = self.schedule
        self.handover_v = 0.0
        if schedule is not None and schedule.changed(r_v):
            before = self.u0
            self.k, self.u0 = schedule_line(
                schedule.points,
                r_v,
                gain=self.gain,
                offset_v=self.offset_v,
                gain_range=self.gain_range,
            )
            self.handover_v = self.u0 - before
        u_m = self.u0 + (r_v + (self.tau_s / self.lag_s) * (r_v - y_m)) / self.k
        u_m = min(max(u_m, self.u_min_v), self.u_max_v)
        self._now = Reference(u_m, y_ref, self._d)
        return self._now

    def advance(self, dt_s: float) -> None:
        """Step the model over this cycle with its input held (once per update)."""
        now, line = self._now, self._line
        if now is None or line is None:
            return
        self._now = None
        steps = 1 if dt_s == self._dt0 else max(1, round(dt_s / self._dt0))
        decay = self._decay
        y_ss = self.k * (now.u_ff_v - self.u0)
        y_m = line[-1]
        for _ in range(steps):
            y_m = y_ss + (y_m - y_ss) * decay
            line.append(y_m)

    def observe(self, u_v: float, level_v: float, dt_s: float) -> None:
        """The output the law gave and the level it read this cycle (the schedule's
        averages)."""
        if self.schedule is not None:
            self.schedule.observe(u_v, level_v, dt_s)


def _col(items: Sequence[Any], name: str) -> np.ndarray:
    return np.array([float(getattr(item, name)) for item in items])


class ReferenceArray:
    """``ReferenceModel`` over runs (fixed dt), for the runs whose gains have one; the
    batch form beside the scalar one. The averages are vectorised in the same order of
    operations; the schedule's events (a setpoint change) run ``Schedule.changed`` and
    ``schedule_line`` per run that changed, so both forms take the same points."""

    def __init__(
        self, gains: Sequence[Any], u_min_v: float, u_max_v: float, derivative_tau_s: np.ndarray
    ):
        self.on = _col(gains, "reference_gain") > 0.0
        self.gain = np.where(self.on, _col(gains, "reference_gain"), 1.0)
        self.tau = np.where(self.on, _col(gains, "reference_tau_s"), 1.0)
        self.dead = _col(gains, "reference_dead_time_s")
        self.lag = _col(gains, "reference_lag_s")
        self.weight = _col(gains, "reference_weight")
        self.gain_range = _col(gains, "reference_gain_range")
        self.offset = np.array([float(getattr(g, "reference_offset_v", 0.0)) for g in gains])
        self.adapt = self.on & (self.gain_range > 1.0)
        self.k = self.gain.copy()
        self.u0 = np.where(self.on, self.offset, 0.0)
        self.lo = u_min_v
        self.hi = np.maximum(u_min_v, u_max_v - _col(gains, "reference_headroom_v"))
        self.tau_d = derivative_tau_s
        self.buf: np.ndarray | None = None
        self.handover = np.zeros(self.on.size)
        self.handing = False

    def _start(self, theta: np.ndarray, dt: float) -> None:
        n = theta.size
        self.delay = np.maximum(0, np.round(self.dead / dt)).astype(int)
        self.size = int(self.delay.max()) + 1
        self.buf = np.repeat(theta[:, None], self.size, axis=1)
        self.pos = 0  # column of y_m(k)
        self.rows = np.arange(n)
        self.d = np.zeros(n)
        self.y_ref_last = theta.copy()
        self.decay = np.array([math.exp(-dt / t) for t in self.tau])
        self.runs = np.flatnonzero(self.adapt)
        self.schedules = {
            int(i): Schedule(float(self.tau[i]), dt, self.lo, float(self.hi[i])) for i in self.runs
        }
        self.avg_a = np.array([self.schedules[int(i)].a for i in self.runs])
        self.settle = SETTLE_TAUS * self.tau[self.runs]
        self.steady = np.zeros(self.runs.size)
        self.u_avg = np.zeros(self.runs.size)
        self.level_avg = np.zeros(self.runs.size)
        self.r_last = np.full(n, np.nan)

    def now(
        self, r: np.ndarray, theta: np.ndarray, dt: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u_ff, y_ref, D(y_ref)); every run not using the model gets (0, r, r_dot)."""
        if self.buf is None:
            self._start(theta, dt)
            y_ref = theta.copy()
        else:
            assert self.buf is not None
            y_ref = self.buf[self.rows, (self.pos - self.delay) % self.size]
            self.d = (self.tau_d * self.d + y_ref - self.y_ref_last) / (self.tau_d + dt)
        assert self.buf is not None
        self.y_ref_last = y_ref
        if self.handing:
            self.handover[:] = 0.0
            self.handing = False
        if self.runs.size:
            self._events(r)
        y_m = self.buf[:, self.pos]
        u_m = self.u0 + (r + (self.tau / self.lag) * (r - y_m)) / self.k
        u_m = np.minimum(np.maximum(u_m, self.lo), self.hi)
        self.u_m = u_m
        return np.where(self.on, self.weight * u_m, 0.0), y_ref, self.d

    def _events(self, r: np.ndarray) -> None:
        """Setpoint changes of the adapting runs: ``Schedule.changed`` per run."""
        rr = r[self.runs]
        last = self.r_last[self.runs]
        self.r_last[self.runs] = rr
        changed = ~np.isnan(last) & (rr != last)
        if not changed.any():
            return
        for j in np.flatnonzero(changed):
            i = int(self.runs[j])
            sched = self.schedules[i]
            sched.r_last = float(last[j])
            sched.steady_s = float(self.steady[j])
            sched.u_avg = float(self.u_avg[j])
            sched.level_avg = float(self.level_avg[j])
            sched.changed(float(rr[j]))
            self.steady[j] = sched.steady_s
            before = self.u0[i]
            self.k[i], self.u0[i] = schedule_line(
                sched.points,
                float(rr[j]),
                gain=float(self.gain[i]),
                offset_v=float(self.offset[i]),
                gain_range=float(self.gain_range[i]),
            )
            self.handover[i] = self.u0[i] - before
            self.handing = True

    def observe(self, u: np.ndarray, theta: np.ndarray, dt: float) -> None:
        """``Schedule.observe`` for the adapting runs."""
        if not self.runs.size:
            return
        steady = self.steady + dt
        self.steady = steady
        uu, yy = u[self.runs], theta[self.runs]
        first = (steady >= self.settle) & (steady - dt < self.settle)
        on = steady >= self.settle
        a = self.avg_a
        u_next = np.where(first, uu, self.u_avg + a * (uu - self.u_avg))
        y_next = np.where(first, yy, self.level_avg + a * (yy - self.level_avg))
        self.u_avg = np.where(on, u_next, self.u_avg)
        self.level_avg = np.where(on, y_next, self.level_avg)

    def advance(self) -> None:
        assert self.buf is not None
        y_ss = self.k * (self.u_m - self.u0)
        y_m = y_ss + (self.buf[:, self.pos] - y_ss) * self.decay
        self.pos = (self.pos + 1) % self.size
        self.buf[:, self.pos] = y_m
