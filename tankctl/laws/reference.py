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
    ):
        self.gain = gain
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
        u_m = (r_v + (self.tau_s / self.lag_s) * (r_v - y_m)) / self.gain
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
        y_ss = self.gain * now.u_ff_v
        y_m = line[-1]
        for _ in range(steps):
            y_m = y_ss + (y_m - y_ss) * decay
            line.append(y_m)
