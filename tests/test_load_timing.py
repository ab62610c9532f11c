"""Load rejection does not depend on when the load comes (issue 21, item 5): a −0.5 V
load 150, 300 and 900 s after a settled step at 30 and 50 %, default gains on Eq 29.

Asserted on the tank's true level (the batch's ``true_level_v``): the loop's own
recovery. The measured level, smoothed over 1 s as ``tankctl.batch.judge`` reads it,
can take ~30 s longer on some of these cases: the recovery overshoots by ~0.17 % of
span, just inside the ±0.2 % band, and a 12-bit reading (0.1 % per step) of that hump
crosses the band or not depending on the noise draw (docs/control.md)."""

from __future__ import annotations

import numpy as np
import pytest

from tankctl.batch import simulate_batch
from tankctl.config import FopdtPlant, LoadStep, Profile, SetpointChange, load_gains, load_rig

RIG = load_rig("sim")[0]
BAND_PCT = 0.2


def recovery_s(level_v: np.ndarray, t_load_s: float, target_pct: float) -> float:
    """From the load until the level is back within ±0.2 % of span for good."""
    k0 = round(t_load_s / 0.1)
    outside = np.flatnonzero(np.abs(level_v[k0:] * 20.0 - target_pct) > BAND_PCT)
    return float((outside[-1] + 1) * 0.1) if outside.size else 0.0


@pytest.mark.parametrize("target_pct", [30.0, 50.0])
def test_load_recovery_is_the_same_150_300_and_900_s_after_the_step(target_pct: float) -> None:
    gains = load_gains("default")[0]
    times = []
    for after_s in (150.0, 300.0, 900.0):
        profile = Profile(
            name="load timing",
            duration_s=after_s + 200.0,
            setpoints=(SetpointChange(0.0, target_pct),),
            loads=(LoadStep(after_s, None, -0.5),),
        )
        run = simulate_batch(
            "ntsmc", [gains], [FopdtPlant()], rig=RIG, profile=profile, record=("true_level_v",)
        )
        times.append(recovery_s(run["true_level_v"][0], after_s, target_pct))
    assert max(times) <= 60.0, times
    assert max(times) - min(times) <= 1.0, times
