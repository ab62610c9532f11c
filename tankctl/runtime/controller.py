"""The active law with bumpless switching, behind the filtered derivative and the setpoint
path (tankctl/control/: their scalar and array forms), and the optional Smith predictor
(docs/laws.md).

The derivative filter and the setpoint path run every cycle whatever the mode,
so a switch (law to law, MANUAL to AUTO) starts from current values.
"""

from __future__ import annotations

from tankctl.config import GainSet, OutputLimits, PredictorModel
from tankctl.control.derivative import DerivativeFilter
from tankctl.control.predictor import SmithPredictor
from tankctl.control.setpoint import SetpointPath
from tankctl.laws import Law, LawInput, LawOutput, make_law

__all__ = ["Controller", "DerivativeFilter", "SetpointPath"]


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
        """The Smith predictor's θ and θ̇ for the law (tankctl/control/predictor.py)."""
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
