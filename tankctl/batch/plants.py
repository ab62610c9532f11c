"""The plant set of a batch: each run's plant, grouped by kind.

Each group holds the runs (column indexes) that share one plant kind and steps them
with that plant's array form, which lives beside its scalar form in
``tankctl.hal.sim.plants``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tankctl.config import Plant
from tankctl.hal.sim.plants import FopdtArray, PlantArray, SecondOrderArray, TorricelliArray

Array = np.ndarray


class BatchPlants:
    """All runs' plants: one group per model kind, scattered into one level vector."""

    def __init__(self, per_run: Sequence[Plant], dt_s: float):
        self.n = len(per_run)
        self.groups: list[tuple[Array, PlantArray]] = []
        for kind, cls in (
            ("fopdt", FopdtArray),
            ("second_order", SecondOrderArray),
            ("torricelli", TorricelliArray),
        ):
            idx = np.array([i for i, p in enumerate(per_run) if p.model == kind], dtype=np.int64)
            if idx.size:
                self.groups.append((idx, cls([per_run[i] for i in idx], dt_s)))
        self.level_v = np.zeros(self.n)
        for idx, group in self.groups:
            self.level_v[idx] = group.level_v
        self._whole = len(self.groups) == 1 and self.groups[0][0].size == self.n

    def set_outflow_factor(self, factor: float) -> None:
        """A hand-valve change for every run (``hal.sim.plants``)."""
        for _, group in self.groups:
            group.set_outflow_factor(factor)

    def step(self, u_v: Array) -> Array:
        if self._whole:
            self.level_v = self.groups[0][1].step(u_v)
            return self.level_v
        level = np.empty(self.n)
        for idx, group in self.groups:
            level[idx] = group.step(u_v[idx])
        self.level_v = level
        return level
