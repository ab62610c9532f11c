"""Which model a run's Smith predictor uses: a model file's ``predictor:`` section, the
rig file's, or the sim plant's. The predictor itself, scalar and array forms:
tankctl/control/predictor.py.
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
