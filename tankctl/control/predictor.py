"""Smith predictor: dead-time compensation in front of any law (docs/laws.md).

The law sees the model's undelayed prediction corrected by the measured mismatch:

    θ_seen = θ_model,undelayed + (θ_measured − θ_model,delayed)
           = θ_measured + c,   c = θ_model,undelayed − θ_model,delayed

Both models are the identified FOPDT, discretized exactly as the virtual tank's
``Fopdt`` plant (the same class), driven by the applied output. Being linear,
they run in deviation from the output ``u_ref`` at which they were (re)started,
so a restart from any steady state gives c = 0 and no bump. The law's θ̇ is
D(θ_measured) + D(c) with the same filtered difference.

The models step in the law's update with the output applied since the previous
cycle (the runtime passes it), once per elapsed period. Outside AUTO the law is
not updated, so MANUAL → AUTO restarts the models at the last applied output.
A cycle the runtime holds (a reading outside NE43, shorter than the persistence)
does not reach the law either: the models then fall behind by that many periods,
which the measured-mismatch term absorbs.

Which model a run uses (a model file, the rig's ``predictor:``) is the runtime's
choice: tankctl/runtime/predictor.py.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from tankctl.config import FopdtPlant, PredictorModel
from tankctl.control.derivative import DerivativeArray
from tankctl.hal.sim.plants import Fopdt

Array = np.ndarray


def predictor_models(model: PredictorModel) -> tuple[FopdtPlant, FopdtPlant]:
    """(undelayed, delayed) FOPDT plants of the model, both starting at rest at 0."""
    fast = FopdtPlant(gain=model.gain, tau_s=model.tau_s, dead_time_s=0.0)
    slow = FopdtPlant(gain=model.gain, tau_s=model.tau_s, dead_time_s=model.dead_time_s)
    return fast, slow


class SmithPredictor:
    """The scalar form (the runtime's ``Controller``): the correction c."""

    def __init__(self, model: PredictorModel, period_s: float):
        self.model = model
        self.period_s = period_s
        self.restart(0.0)
        self._started = False

    def restart(self, u_ref_v: float) -> None:
        """Start the models at rest at ``u_ref_v`` (correction 0)."""
        fast, slow = predictor_models(self.model)
        self._fast = Fopdt(fast, self.period_s)
        self._slow = Fopdt(slow, self.period_s)
        self._u_ref = u_ref_v
        self._started = True

    def correction(self, last_u_v: float, dt_s: float) -> float:
        """Advance the models by the elapsed periods with the applied output; return c."""
        if self._started:
            du = last_u_v - self._u_ref
            for _ in range(max(1, round(dt_s / self.period_s))):
                self._fast.step(du)
                self._slow.step(du)
        self._started = True
        return self._fast.level_v - self._slow.level_v


class PlantGroup(Protocol):
    """A group of plant models stepped together (``tankctl.hal.sim.plants.FopdtArray``)."""

    level_v: Array

    def step(self, u_v: Array) -> Array: ...


class SmithArray:
    """The array form (every run from rest at 0 V, one period per cycle): θ and θ̇ as
    the law sees them. ``fast`` and ``slow`` are the groups of ``predictor_models``."""

    def __init__(self, fast: PlantGroup, slow: PlantGroup, derivative_tau_s: Array):
        self.fast, self.slow = fast, slow
        self.rate = DerivativeArray(derivative_tau_s)
        self._started = False

    def update(
        self, theta_v: Array, theta_dot: Array, last_u_v: Array, dt_s: float
    ) -> tuple[Array, Array]:
        if self._started:
            self.fast.step(last_u_v)
            self.slow.step(last_u_v)
        self._started = True
        c = self.fast.level_v - self.slow.level_v
        return theta_v + c, theta_dot + self.rate.update(c, dt_s)
