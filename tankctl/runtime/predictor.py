"""Smith predictor: dead-time compensation in front of any law (docs/laws.md, issue 8).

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
"""

from __future__ import annotations

from pathlib import Path

from tankctl.config import (
    FopdtPlant,
    PredictorModel,
    RigConfig,
    SimHardware,
    TorricelliPlant,
    read_yaml,
)
from tankctl.core.errors import ConfigError
from tankctl.hal.sim.plants import Fopdt


def predictor_models(model: PredictorModel) -> tuple[FopdtPlant, FopdtPlant]:
    """(undelayed, delayed) FOPDT plants of the model, both starting at rest at 0."""
    fast = FopdtPlant(gain=model.gain, tau_s=model.tau_s, dead_time_s=0.0)
    slow = FopdtPlant(gain=model.gain, tau_s=model.tau_s, dead_time_s=model.dead_time_s)
    return fast, slow


class SmithPredictor:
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


def model_from_file(path: str) -> PredictorModel:
    """A ``predictor:`` section (gain, tau_s, dead_time_s) from a model or rig file;
    the file's other keys belong to whoever wrote it (``tankctl identify``)."""
    from tankctl.config import typedload

    p = Path(path)
    if not p.is_file():
        raise ConfigError("predictor model file not found", file=path)
    data = read_yaml(p)
    if not isinstance(data, dict) or "predictor" not in data:
        raise ConfigError("no 'predictor:' section (gain, tau_s, dead_time_s)", file=path)
    return typedload.load(PredictorModel, data["predictor"], file=path, prefix="predictor")


def model_for_rig(rig: RigConfig) -> PredictorModel | None:
    """The rig file's identified model: its ``predictor:`` section, else the sim plant's."""
    if rig.predictor is not None:
        return rig.predictor
    hw = rig.hardware
    if isinstance(hw, SimHardware):
        plant = hw.plant
        if isinstance(plant, FopdtPlant):
            return PredictorModel(plant.gain, plant.tau_s, plant.dead_time_s)
        if isinstance(plant, TorricelliPlant):
            return PredictorModel(
                plant.identified_gain, plant.identified_tau_s, plant.identified_dead_time_s
            )
    return None
