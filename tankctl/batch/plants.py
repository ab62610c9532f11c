"""Plant models of the virtual tank over a batch of runs.

Each group holds the runs (column indexes) that share one plant kind; its
constants come from the scalar models in ``tankctl.hal.sim.plants`` (so they are
the same numbers) and the arithmetic is written in the same order.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tankctl.config import FopdtPlant, Plant, SecondOrderPlant
from tankctl.core.units import SPAN_V, pct_to_v
from tankctl.hal.sim.plants import Fopdt, SecondOrder, Torricelli

Array = np.ndarray


class DelayRing:
    """Input history per run for dead times of whole + fractional samples (ring buffer).

    ``push(u)`` returns (older, newer) = (u[n − whole − 1], u[n − whole]), zero before
    the start, as ``hal.plants._DelayLine`` does.
    """

    def __init__(self, whole: Array):
        self.whole = whole.astype(np.int64)
        self.size = int(self.whole.max()) + 2
        self.hist = np.zeros((self.size, whole.size))
        self.cols = np.arange(whole.size)
        self.n = 0

    def push(self, u: Array) -> tuple[Array, Array]:
        self.n += 1
        size = self.size
        self.hist[self.n % size] = u
        newer = self.hist[(self.n - self.whole) % size, self.cols]
        older = self.hist[(self.n - self.whole - 1) % size, self.cols]
        return older, newer


class FopdtGroup:
    def __init__(self, cfgs: Sequence[FopdtPlant], dt_s: float):
        self.models = models = [Fopdt(c, dt_s) for c in cfgs]
        self._gather()
        self.level_v: Array = np.array([m.level_v for m in models])
        self.delay = DelayRing(np.array([m._delay.whole for m in models]))

    def _gather(self) -> None:
        models = self.models
        self.a = np.array([m._a for m in models])
        self.b_new = np.array([m._b_new for m in models])
        self.b_old = np.array([m._b_old for m in models])

    def set_outflow_factor(self, factor: float) -> None:
        for m in self.models:
            m.set_outflow_factor(factor)
        self._gather()

    def step(self, u_v: Array) -> Array:
        older, newer = self.delay.push(u_v)
        level_v: Array = self.a * self.level_v + self.b_new * newer + self.b_old * older
        self.level_v = level_v
        return level_v


class SecondOrderGroup:
    def __init__(self, cfgs: Sequence[SecondOrderPlant], dt_s: float):
        self.models = models = [SecondOrder(c, dt_s) for c in cfgs]
        self._gather()
        self.level_v: Array = np.array([m.level_v for m in models])
        self.rate_v_s = np.zeros(len(models))

    def _gather(self) -> None:
        models = self.models
        self.p = [[np.array([m._p[i][j] for m in models]) for j in range(2)] for i in range(2)]
        self.g = [np.array([m._g[i] for m in models]) for i in range(2)]

    def set_outflow_factor(self, factor: float) -> None:
        for m in self.models:
            m.set_outflow_factor(factor)
        self._gather()

    def step(self, u_v: Array) -> Array:
        p, g = self.p, self.g
        x0, x1 = self.level_v, self.rate_v_s
        level_v: Array = p[0][0] * x0 + p[0][1] * x1 + g[0] * u_v
        self.rate_v_s = p[1][0] * x0 + p[1][1] * x1 + g[1] * u_v
        self.level_v = level_v
        return level_v


class TorricelliGroup:
    SUBSTEPS = Torricelli.SUBSTEPS

    def __init__(self, cfgs: Sequence[Plant], dt_s: float):
        models = [Torricelli(c, dt_s) for c in cfgs]  # type: ignore[arg-type]
        self.dt_s = dt_s
        self.area = np.array([m.area for m in models])
        self.k_pump = np.array([m.k_pump for m in models])
        self.k_valve = np.array([m.k_valve for m in models])
        self.k_valve_built = self.k_valve
        self.frac = np.array([m._delay.frac for m in models])
        self.level_v = np.array([pct_to_v(c.initial_level_pct) for c in cfgs])
        self.delay = DelayRing(np.array([m._delay.whole for m in models]))

    def set_outflow_factor(self, factor: float) -> None:
        self.k_valve = self.k_valve_built * factor

    def _rate(self, h: Array, u: Array) -> Array:
        rate: Array = (self.k_pump * u - self.k_valve * np.sqrt(np.maximum(h, 0.0))) / self.area
        return rate

    def _integrate(self, h: Array, u: Array, span_s: Array) -> Array:
        dt = span_s / self.SUBSTEPS
        h0 = h
        for _ in range(self.SUBSTEPS):
            k1 = self._rate(h, u)
            k2 = self._rate(h + 0.5 * dt * k1, u)
            k3 = self._rate(h + 0.5 * dt * k2, u)
            k4 = self._rate(h + dt * k3, u)
            h = h + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            h = np.minimum(np.maximum(h, 0.0), SPAN_V)
        return np.where(span_s > 0.0, h, h0)

    def step(self, u_v: Array) -> Array:
        older, newer = self.delay.push(u_v)
        h = self._integrate(self.level_v, older, self.frac * self.dt_s)
        self.level_v = self._integrate(h, newer, (1.0 - self.frac) * self.dt_s)
        return self.level_v


PlantGroup = FopdtGroup | SecondOrderGroup | TorricelliGroup


class BatchPlants:
    """All runs' plants: one group per model kind, scattered into one level vector."""

    def __init__(self, per_run: Sequence[Plant], dt_s: float):
        self.n = len(per_run)
        self.groups: list[tuple[Array, PlantGroup]] = []
        for kind, cls in (
            ("fopdt", FopdtGroup),
            ("second_order", SecondOrderGroup),
            ("torricelli", TorricelliGroup),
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
