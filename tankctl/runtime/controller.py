"""What sits between the measurement and a law: the filtered derivative, the setpoint
path, and the active law with bumpless switching (docs/laws.md).

The derivative filter and the setpoint path run every cycle whatever the mode,
so a switch (law to law, MANUAL to AUTO) starts from current values.
"""

from __future__ import annotations

import math

from tankctl.config import GainSet, OutputLimits, PredictorModel
from tankctl.laws import Law, LawInput, LawOutput, make_law
from tankctl.runtime.predictor import SmithPredictor


class DerivativeFilter:
    """D_k = (τ·D_{k−1} + θ_k − θ_{k−1}) / (τ + T_s): a first-order filtered difference.

    Never a raw backward difference of a quantized signal: 12-bit steps at 10 ms
    make ~0.5 V/s of derivative noise.
    """

    def __init__(self, tau_s: float):
        self.tau_s = tau_s
        self.value = 0.0
        self._last: float | None = None

    def update(self, theta_v: float, dt_s: float) -> float:
        last = self._last
        self._last = theta_v
        if last is None:
            return self.value
        self.value = (self.tau_s * self.value + theta_v - last) / (self.tau_s + dt_s)
        return self.value


class SetpointPath:
    """r, ṙ, r̈ from the operator's target: a step, a ramp, or a first-order filter."""

    def __init__(self, *, tau_s: float = 0.0, ramp_v_per_s: float = 0.0):
        self.tau_s = tau_s
        self.ramp_v_per_s = ramp_v_per_s
        self.target_v = 0.0
        self.r_v: float | None = None

    def set_target(self, target_v: float) -> None:
        self.target_v = target_v

    def start_at(self, r_v: float) -> None:
        """Where a filtered or ramped path begins (the measured level at the start)."""
        if self.r_v is None:
            self.r_v = r_v

    def update(self, dt_s: float) -> tuple[float, float, float]:
        target = self.target_v
        r = self.r_v
        if r is None or (self.tau_s == 0.0 and self.ramp_v_per_s == 0.0):
            self.r_v = target
            return target, 0.0, 0.0
        if self.tau_s > 0.0:
            r = target + (r - target) * math.exp(-dt_s / self.tau_s)
            self.r_v = r
            r_dot = (target - r) / self.tau_s
            return r, r_dot, -r_dot / self.tau_s
        step = self.ramp_v_per_s * dt_s
        if abs(target - r) <= step:
            self.r_v = target
            return target, 0.0, 0.0
        rate = math.copysign(self.ramp_v_per_s, target - r)
        self.r_v = r + math.copysign(step, target - r)
        return self.r_v, rate, 0.0


class Controller:
    def __init__(
        self,
        gains: GainSet,
        limits: OutputLimits,
        law_name: str,
        *,
        setpoint_tau_s: float = 0.0,
        setpoint_ramp_v_per_s: float = 0.0,
        predictor: PredictorModel | None = None,
        period_s: float = 0.1,
    ):
        self.gains = gains
        self.limits = limits
        self.law: Law = make_law(law_name, gains, limits)
        self.derivative = DerivativeFilter(gains.derivative_tau_for(law_name))
        # The run's (or profile's) ramp or filter wins; without one the gain set may carry
        # a setpoint filter for its law (part of a two-degree-of-freedom gain set).
        self._run_has_path = setpoint_tau_s > 0.0 or setpoint_ramp_v_per_s > 0.0
        if not self._run_has_path:
            setpoint_tau_s = gains.setpoint_tau_for(law_name)
        self.path = SetpointPath(tau_s=setpoint_tau_s, ramp_v_per_s=setpoint_ramp_v_per_s)
        self.bumpless_pending = False
        self.predictor = None if predictor is None else SmithPredictor(predictor, period_s)
        self._correction_rate = DerivativeFilter(self.derivative.tau_s)
        self._restart_predictor = False

    @property
    def name(self) -> str:
        return self.law.name

    def setpoint_v(self) -> float:
        """r the law would see now (the path value, or the target before the first cycle)."""
        return self.path.r_v if self.path.r_v is not None else self.path.target_v

    def inputs(self, theta_v: float, dt_s: float) -> LawInput:
        theta_dot = self.derivative.update(theta_v, dt_s)
        self.path.start_at(theta_v)
        r, r_dot, r_ddot = self.path.update(dt_s)
        return LawInput(r, r_dot, r_ddot, theta_v, theta_dot, dt_s)

    def switch(self, law_name: str) -> None:
        """Replace the law; its first update will start from the last applied output."""
        self.law = make_law(law_name, self.gains, self.limits)
        if not self._run_has_path:
            self.path.tau_s = self.gains.setpoint_tau_for(law_name)
        # A law may carry its own filter τ; the filter keeps its state across the switch.
        self.derivative.tau_s = self._correction_rate.tau_s = self.gains.derivative_tau_for(
            law_name
        )
        self.bumpless_pending = True

    def request_bumpless(self) -> None:
        """Called on MANUAL → AUTO: the next update starts from the last applied output."""
        self.law.reset()
        self.bumpless_pending = True
        self._restart_predictor = True  # its models did not see the MANUAL outputs

    def _predict(self, x: LawInput, last_u_v: float) -> LawInput:
        """The Smith predictor's θ and θ̇ for the law (tankctl.runtime.predictor)."""
        assert self.predictor is not None
        if self._restart_predictor:
            self._restart_predictor = False
            self.predictor.restart(last_u_v)
            self._correction_rate = DerivativeFilter(self.derivative.tau_s)
        c = self.predictor.correction(last_u_v, x.dt_s)
        c_dot = self._correction_rate.update(c, x.dt_s)
        return x._replace(theta_v=x.theta_v + c, theta_dot=x.theta_dot + c_dot)

    def update(self, x: LawInput, last_u_v: float) -> LawOutput:
        if self.predictor is not None:
            x = self._predict(x, last_u_v)
        if self.bumpless_pending:
            self.bumpless_pending = False
            self.law.initialize(last_u_v, x)
        return self.law.update(x)
