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

With ``gain_range`` > 1 the model's K is re-estimated at each setpoint change that
follows at least T of a steady setpoint: the plant's apparent static gain, mean level
over mean output (both low-passed with T), within [K/range, K·range]. A plant 1.33×
stronger than its model then gets the feedforward it needs for the next step instead of
1.33× too much (the first step, from rest, uses the model's K).

The reference derivative is the same first-order filtered difference as the
runtime's θ̇ (``runtime.controller.DerivativeFilter``), so ė = D(y_ref) − D(θ)
compares like with like.
"""

from __future__ import annotations

import math
from collections import deque
from typing import NamedTuple


class Reference(NamedTuple):
    u_ff_v: float
    """The model's input this cycle (V), fed forward."""
    r_v: float
    """y_ref: the model's output one dead time ago (V), the law's setpoint."""
    r_dot: float
    """Filtered difference of y_ref (V/s), as the runtime filters θ̇."""


class ReferenceModel:
    """The FOPDT reference of the module doc, stepped once per law update.

    :param gain: K (V/V); :param tau_s: T (s); :param dead_time_s: L (s);
    :param lag_s: λ, the reference loop's time constant once out of the clamp (s);
    :param u_min_v: lower clamp of u_m; :param u_max_v: upper clamp of u_m (the
        output limit less the headroom left to feedback);
    :param derivative_tau_s: τ of the filtered difference of y_ref.
    :param gain_range: > 1: at each setpoint change after at least T of a steady
        setpoint, the model's gain becomes the plant's apparent static gain, the mean
        level over the mean output (both low-passed with T), kept within
        [K/range, K·range]; 1: the model's K throughout.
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
    ):
        self.gain = gain
        self.gain_range = gain_range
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
        self._u_avg: float | None = None
        self._level_avg = 0.0
        self._r_last: float | None = None
        self._steady_s = 0.0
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
        if self.gain_range > 1.0:
            self._adapt(r_v, dt_s)
        u_m = (r_v + (self.tau_s / self.lag_s) * (r_v - y_m)) / self.k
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
        y_ss = self.k * now.u_ff_v
        y_m = line[-1]
        for _ in range(steps):
            y_m = y_ss + (y_m - y_ss) * decay
            line.append(y_m)

    def _adapt(self, r_v: float, dt_s: float) -> None:
        """At a setpoint change after ≥ T steady: K := mean level / mean output."""
        last = self._r_last
        self._r_last = r_v
        if last is None or r_v == last:
            self._steady_s += dt_s
            return
        u_avg = self._u_avg
        if self._steady_s >= self.tau_s and u_avg is not None and u_avg > 0.1:
            k = self._level_avg / u_avg
            lo, hi = self.gain / self.gain_range, self.gain * self.gain_range
            self.k = lo if k < lo else (hi if k > hi else k)
        self._steady_s = 0.0

    def observe(self, u_v: float, level_v: float) -> None:
        """The output the law gave and the level it read this cycle (the averages of
        the gain adaptation, low-passed with T)."""
        if self.gain_range <= 1.0:
            return
        if self._u_avg is None:
            self._u_avg, self._level_avg = u_v, level_v
            return
        a = 1.0 - self._decay
        self._u_avg += a * (u_v - self._u_avg)
        self._level_avg += a * (level_v - self._level_avg)
