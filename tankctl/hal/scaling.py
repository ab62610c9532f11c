"""AI volts → level, NE43 classification: shared by every backend."""

from __future__ import annotations

import math

from tankctl.config import Scaling
from tankctl.core.units import NE43_HIGH_V, NE43_LOW_V
from tankctl.hal import Reading, Status


def classify(ai_raw_v: float) -> Status:
    """NAMUR NE43 on one sample: below 3.6 mA or above 21 mA, or NaN, is a sensor fault."""
    if not math.isfinite(ai_raw_v) or ai_raw_v < NE43_LOW_V or ai_raw_v > NE43_HIGH_V:
        return Status.SENSOR_FAULT
    return Status.OK


def to_reading(ai_raw_v: float, scaling: Scaling) -> Reading:
    level_v = scaling.gain * (ai_raw_v - scaling.offset_v)
    return Reading(ai_raw_v, level_v, classify(ai_raw_v))


def two_point(ai_empty_v: float, ai_known_v: float, known_level_pct: float) -> Scaling:
    """Calibration from two measured points: empty tank and a known level."""
    from tankctl.core.units import pct_to_v

    if known_level_pct <= 0.0:
        raise ValueError("the known level must be above 0 %")
    if ai_known_v <= ai_empty_v:
        raise ValueError("the reading at the known level must be above the empty reading")
    return Scaling(gain=pct_to_v(known_level_pct) / (ai_known_v - ai_empty_v), offset_v=ai_empty_v)
