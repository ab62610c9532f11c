"""The on-delay rule of the level alarms: a condition fires once it has held without a
break for ``delay_s`` (within 1e-9 s, so a delay that is a whole number of samples is
not lost to rounding of the sample times).

Both forms side by side: ``OnDelay`` (one condition, for ``tankctl.runtime.safety``'s
alarms) and ``OnDelayArray`` (one element per run, for ``tankctl.batch``'s HH trip).
"""

from __future__ import annotations

import numpy as np

EPS_S = 1e-9

Array = np.ndarray


class OnDelay:
    """One condition; ``since_s`` is when it started holding (None: not holding)."""

    __slots__ = ("delay_s", "since_s")

    def __init__(self, delay_s: float):
        self.delay_s = delay_s
        self.since_s: float | None = None

    def update(self, holds: bool, t_s: float) -> bool:
        """Record the condition at ``t_s``; True once it has held for the delay."""
        if not holds:
            self.since_s = None
            return False
        if self.since_s is None:
            self.since_s = t_s
        return t_s - self.since_s >= self.delay_s - EPS_S

    def reset(self) -> None:
        self.since_s = None


class OnDelayArray:
    """One condition per run; ``since_s`` is NaN where it does not hold."""

    def __init__(self, n: int, delay_s: float):
        self.delay_s = delay_s
        self.since_s: Array = np.full(n, np.nan)

    def update(self, holds: Array, t_s: float) -> Array:
        since = np.where(holds, np.where(np.isnan(self.since_s), t_s, self.since_s), np.nan)
        self.since_s = since
        fired: Array = holds & (t_s - since >= self.delay_s - EPS_S)
        return fired
