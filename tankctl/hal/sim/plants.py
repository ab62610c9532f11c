"""Plant models of the virtual tank, stepped at a fixed sample time with the input held.

Every model has ``level_v`` (true level, volts of span) and ``step(u_v)``: advance
one sample with pump command ``u_v`` applied from now on (zero-order hold).

- ``Fopdt``: Eq 29 discretized exactly (ZOH) with the dead time as a delay line of
  an integer plus a fractional number of samples (modified z-transform).
- ``SecondOrder``: Eq 30/32, exact ZOH discretization via the matrix exponential.
- ``Torricelli``: nonlinear tank with √h outflow, RK4, clipped at empty and full.

Each has its array form beside it (``FopdtArray``, ``SecondOrderArray``,
``TorricelliArray``: one element per run, for ``tankctl.batch``), built from the
scalar models so the constants are the same numbers and the 1e-9 parity holds
(tests/test_batch.py).

``set_outflow_factor(f)`` models a hand-valve change: the outflow term (y/T of the FOPDT,
b·θ of Eq 30, k_valve·√h of the tank) is multiplied by f from the next sample on.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np

from tankctl.config import FopdtPlant, Plant, SecondOrderPlant, TorricelliPlant
from tankctl.core.units import F28, F63, SPAN_V, pct_to_v


class _DelayLine:
    """Input history for a dead time of ``delay_s`` at sample time ``dt_s``.

    Over one sample the delayed input is the older value for the fraction ``frac``
    and the newer one for the rest: (u[n−d−1], u[n−d]).
    """

    def __init__(self, delay_s: float, dt_s: float):
        samples = delay_s / dt_s
        self.whole = math.floor(samples + 1e-9)
        self.frac = max(0.0, samples - self.whole)
        self.frac = 0.0 if self.frac < 1e-9 else self.frac
        self._hist: deque[float] = deque([0.0] * (self.whole + 2), maxlen=self.whole + 2)

    def push(self, u_v: float) -> tuple[float, float]:
        """Add the newest input; return (older, newer) delayed inputs for this sample."""
        self._hist.append(u_v)
        return self._hist[0], self._hist[1]


def outflow_factor_at(valves: Sequence[tuple[float, float]], t_s: float) -> float:
    """The outflow factor of the last valve change (t_s, factor) at or before ``t_s``
    (1 before the first): what the plant step ending at ``t_s`` runs with."""
    factor = 1.0
    for start_s, value in valves:
        if start_s > t_s:
            break
        factor = value
    return factor


class Fopdt:
    def __init__(self, cfg: FopdtPlant, dt_s: float):
        self.cfg = cfg
        self.dt_s = dt_s
        self.level_v = pct_to_v(cfg.initial_level_pct)
        self._delay = _DelayLine(cfg.dead_time_s, dt_s)
        self.set_outflow_factor(1.0)

    def set_outflow_factor(self, factor: float) -> None:
        """T·ẏ = K·u − f·y: the gain K/f and the time constant T/f (f = 1: Eq 29)."""
        cfg, dt_s = self.cfg, self.dt_s
        gain, tau_s = cfg.gain / factor, cfg.tau_s / factor
        self._a = math.exp(-dt_s / tau_s)
        # Input changes at fraction `frac` into the sample: exact response to both parts.
        late = math.exp(-(1.0 - self._delay.frac) * dt_s / tau_s)
        self._b_new = gain * (1.0 - late)
        self._b_old = gain * (late - self._a)

    def step(self, u_v: float) -> float:
        older, newer = self._delay.push(u_v)
        self.level_v = self._a * self.level_v + self._b_new * newer + self._b_old * older
        return self.level_v


def expm(m: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with a Taylor series (small matrices)."""
    norm = float(np.max(np.sum(np.abs(m), axis=1)))
    squarings = max(0, math.ceil(math.log2(norm)) + 1) if norm > 0.5 else 0
    scaled = m / (2.0**squarings)
    result = np.eye(m.shape[0])
    term = np.eye(m.shape[0])
    for k in range(1, 20):
        term = term @ scaled / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


class SecondOrder:
    def __init__(self, cfg: SecondOrderPlant, dt_s: float):
        self.cfg = cfg
        self.dt_s = dt_s
        self.set_outflow_factor(1.0)
        self.level_v = pct_to_v(cfg.initial_level_pct)
        self.rate_v_s = 0.0

    def set_outflow_factor(self, factor: float) -> None:
        """θ'' = −a·θ' − f·b·θ + c·u (the self-regulation is the outflow)."""
        cfg = self.cfg
        aug = np.zeros((3, 3))
        aug[0, 1] = 1.0
        aug[1, 0] = -cfg.b * factor
        aug[1, 1] = -cfg.a
        aug[1, 2] = cfg.c
        phi = expm(aug * self.dt_s)
        self._p = [[float(phi[i, j]) for j in range(2)] for i in range(2)]
        self._g = [float(phi[0, 2]), float(phi[1, 2])]

    def step(self, u_v: float) -> float:
        p, g = self._p, self._g
        x0, x1 = self.level_v, self.rate_v_s
        self.level_v = p[0][0] * x0 + p[0][1] * x1 + g[0] * u_v
        self.rate_v_s = p[1][0] * x0 + p[1][1] * x1 + g[1] * u_v
        return self.level_v


def _empty_fill_shape(fraction: float) -> float:
    """Time (in units of 2·area·h∞/q) for a √h tank filled from empty to `fraction` of h∞."""
    x = math.sqrt(fraction)
    return -x - math.log(1.0 - x)


def torricelli_constants(cfg: TorricelliPlant) -> tuple[float, float, float, float]:
    """(area, k_pump, k_valve, dead_time_s) such that a ``step_v`` step from empty,
    fitted with Eq 28, gives back the identified gain, time constant and dead time.

    With k_pump = 1 and q = step_v, h∞ = K·q and k_valve = q/√h∞. Filling from empty,
    t(f) = L + c·(−√f − ln(1 − √f)) with c = 2·area·h∞/q, so T = 1.5·c·(g63 − g28)
    fixes c (hence the area) and t_d = t63 − T fixes L.
    """
    q = cfg.step_v
    h_inf = cfg.identified_gain * q
    k_valve = q / math.sqrt(h_inf)
    g28, g63 = _empty_fill_shape(F28), _empty_fill_shape(F63)
    c = cfg.identified_tau_s / (1.5 * (g63 - g28))
    area = c * q / (2.0 * h_inf)
    dead_time = cfg.identified_dead_time_s + cfg.identified_tau_s - c * g63
    if dead_time < 0.0:
        raise ValueError("identified dead time too short for a √h tank with this time constant")
    return area, 1.0, k_valve, dead_time


class Torricelli:
    SUBSTEPS = 4

    def __init__(self, cfg: TorricelliPlant, dt_s: float):
        self.cfg = cfg
        self.dt_s = dt_s
        self.area, self.k_pump, self.k_valve, self.dead_time_s = torricelli_constants(cfg)
        self.k_valve_built = self.k_valve
        self._delay = _DelayLine(self.dead_time_s, dt_s)
        self.level_v = pct_to_v(cfg.initial_level_pct)

    def set_outflow_factor(self, factor: float) -> None:
        self.k_valve = self.k_valve_built * factor

    def _rate(self, h: float, u: float) -> float:
        return (self.k_pump * u - self.k_valve * math.sqrt(h if h > 0.0 else 0.0)) / self.area

    def _integrate(self, h: float, u: float, span_s: float) -> float:
        if span_s <= 0.0:
            return h
        n = self.SUBSTEPS
        dt = span_s / n
        for _ in range(n):
            k1 = self._rate(h, u)
            k2 = self._rate(h + 0.5 * dt * k1, u)
            k3 = self._rate(h + 0.5 * dt * k2, u)
            k4 = self._rate(h + dt * k3, u)
            h = h + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            h = min(max(h, 0.0), SPAN_V)  # empty tank; overflow at 100 %
        return h

    def step(self, u_v: float) -> float:
        older, newer = self._delay.push(u_v)
        frac = self._delay.frac
        h = self._integrate(self.level_v, older, frac * self.dt_s)
        self.level_v = self._integrate(h, newer, (1.0 - frac) * self.dt_s)
        return self.level_v


# The array forms: one element per run (tankctl.batch), constants from the scalar
# models above so they are the same numbers, arithmetic in the same order.

Array = np.ndarray


class DelayArray:
    """Input history per run for dead times of whole + fractional samples (ring buffer).

    ``push(u)`` returns (older, newer) = (u[n − whole − 1], u[n − whole]), zero before
    the start, as ``_DelayLine`` does.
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


class FopdtArray:
    """``Fopdt`` for one run per element: its constants, the same arithmetic order."""

    def __init__(self, cfgs: Sequence[FopdtPlant], dt_s: float):
        self.models = models = [Fopdt(c, dt_s) for c in cfgs]
        self._gather()
        self.level_v: Array = np.array([m.level_v for m in models])
        self.delay = DelayArray(np.array([m._delay.whole for m in models]))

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


class SecondOrderArray:
    """``SecondOrder`` for one run per element."""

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


class TorricelliArray:
    """``Torricelli`` for one run per element (the same substeps and clipping)."""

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
        self.delay = DelayArray(np.array([m._delay.whole for m in models]))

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


PlantModel = Fopdt | SecondOrder | Torricelli
PlantArray = FopdtArray | SecondOrderArray | TorricelliArray


def make_plant(cfg: Plant, dt_s: float) -> PlantModel:
    if isinstance(cfg, FopdtPlant):
        return Fopdt(cfg, dt_s)
    if isinstance(cfg, SecondOrderPlant):
        return SecondOrder(cfg, dt_s)
    return Torricelli(cfg, dt_s)
