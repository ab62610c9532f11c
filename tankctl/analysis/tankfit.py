"""Whole-staircase fits of the level: an FOPDT and a √h tank with a pump dead zone.

Both models are simulated from the logged output u(t) and fitted by least squares
(Levenberg–Marquardt on finite-difference Jacobians, numpy only) to the logged level
y(t) over the whole staircase, on a grid of ``FIT_DT_S``:

- FOPDT: T·ẏ = K·f(u(t − L)) − y, f the same dead zone's map (u_dz 0: a linear tank);
- √h tank: ẏ = a·f(u(t − L)) − b·√y, with f the dead zone's map (no flow below
  u_dz, the same full scale above it: ``tankctl.hal.sim.actuator.effective_v``),
  a = k_p/A and b = k_v/A (A·dh/dt = k_p·f(u) − k_v·√h, level in volts).

The √h tank is started from its steady states: √y∞ = (a/b)·f(u) is a straight line
in u through the settled points (its zero is the dead zone), and its local time
constant 2·√y/b gives b from the per-step FOPDTs. A VFD ramp shows up as part of L.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

FIT_DT_S = 0.5
"""The fits' integration step (s); both models' time constants are tens of seconds."""

Array = np.ndarray


@dataclass(frozen=True)
class SqrtTank:
    dead_zone_v: float
    inflow_per_s: float
    """a = k_p/A: level volts per second per volt of (dead-zoned) inflow."""
    outflow_per_s: float
    """b = k_v/A: level volts per second per √(level volt)."""
    dead_time_s: float
    full_scale_v: float = 5.0

    def level_v(self, u_v: float) -> float:
        """The steady level at a constant output."""
        return float((self.inflow_per_s / self.outflow_per_s * _zone(u_v, self)) ** 2)

    def local_gain(self, u0_v: float, u1_v: float) -> float:
        """Δy/Δu of a step between two steady outputs."""
        return (self.level_v(u1_v) - self.level_v(u0_v)) / (u1_v - u0_v)

    def local_tau_s(self, level_v: float) -> float:
        return 2.0 * math.sqrt(max(level_v, 0.0)) / self.outflow_per_s


def _zone(u: float | Array, tank: SqrtTank) -> Array:
    dz, fs = tank.dead_zone_v, tank.full_scale_v
    x = np.asarray(u, dtype=float)
    return np.asarray(np.where(x > dz, fs * (x - dz) / (fs - dz), 0.0))


@dataclass(frozen=True)
class Trace:
    """The staircase on the fit grid: time from its start, output and level."""

    t_s: Array
    u_v: Array
    level_v: Array


def resample(t_s: Array, u_v: Array, level_v: Array) -> Trace:
    """Onto FIT_DT_S: u held (zero-order), the level averaged around each point."""
    ok = np.isfinite(level_v) & np.isfinite(u_v)
    t, u, y = t_s[ok], u_v[ok], level_v[ok]
    grid = np.arange(t[0], t[-1], FIT_DT_S)
    idx = np.clip(np.searchsorted(t, grid, side="right") - 1, 0, len(t) - 1)
    edges = grid + 0.5 * FIT_DT_S  # each level sample to its nearest grid point
    bins = np.clip(np.searchsorted(edges, t, side="right"), 0, len(grid) - 1)
    sums = np.bincount(bins, weights=y, minlength=len(grid))
    counts = np.bincount(bins, minlength=len(grid))
    level = np.where(counts > 0, sums / np.maximum(counts, 1), np.interp(grid, t, y))
    return Trace(grid - grid[0], u[idx], level)


def _delayed(trace: Trace, dead_s: float) -> Array:
    """u(t − L) for a fractional L: the held output, interpolated between samples."""
    return np.asarray(np.interp(trace.t_s - dead_s, trace.t_s, trace.u_v, left=trace.u_v[0]))


def _zone_fs(u: Array, dead_zone_v: float, full_scale_v: float) -> Array:
    if dead_zone_v <= 0.0:
        return u
    return np.asarray(
        np.where(
            u > dead_zone_v, full_scale_v * (u - dead_zone_v) / (full_scale_v - dead_zone_v), 0.0
        )
    )


def simulate_fopdt(
    trace: Trace,
    gain: float,
    tau_s: float,
    dead_s: float,
    dead_zone_v: float = 0.0,
    full_scale_v: float = 5.0,
) -> Array:
    u = gain * _zone_fs(_delayed(trace, dead_s), dead_zone_v, full_scale_v)
    decay = math.exp(-FIT_DT_S / max(tau_s, 1e-3))
    y = np.empty_like(u)
    y[0] = level = float(trace.level_v[0])
    for k in range(1, len(u)):
        level = u[k - 1] + (level - u[k - 1]) * decay
        y[k] = level
    return np.asarray(y)


def simulate_sqrt(trace: Trace, tank: SqrtTank) -> Array:
    q = tank.inflow_per_s * _zone(_delayed(trace, tank.dead_time_s), tank)
    b, h = tank.outflow_per_s, FIT_DT_S / 2.0
    y = np.empty_like(trace.level_v)
    y[0] = level = max(float(trace.level_v[0]), 0.0)
    for k in range(1, len(y)):  # two midpoint substeps per grid step
        qk = float(q[k - 1])
        for _ in range(2):
            mid = level + 0.5 * h * (qk - b * math.sqrt(level))
            level = max(level + h * (qk - b * math.sqrt(max(mid, 0.0))), 0.0)
        y[k] = level
    return y


def rms_v(trace: Trace, model: Array) -> float:
    r = trace.level_v - model
    return float(np.sqrt(np.mean(r * r)))


def _levenberg(
    residual: Callable[[Array], Array], p0: Array, lo: Array, hi: Array, iterations: int = 60
) -> Array:
    """Bounded Levenberg–Marquardt with forward-difference Jacobians."""
    p = np.clip(p0, lo, hi)
    r = residual(p)
    cost = float(r @ r)
    damping = 1e-2
    for _ in range(iterations):
        steps = np.maximum(1e-4 * np.abs(p), 1e-5)
        jac = np.column_stack(
            [(residual(p + np.eye(len(p))[i] * steps[i]) - r) / steps[i] for i in range(len(p))]
        )
        jtj, grad = jac.T @ jac, jac.T @ r
        improved = done = False
        while damping < 1e10:
            trial = np.clip(
                p - np.linalg.solve(jtj + damping * np.diag(np.diag(jtj) + 1e-12), grad), lo, hi
            )
            r_trial = residual(trial)
            c_trial = float(r_trial @ r_trial)
            if c_trial < cost:
                done = cost - c_trial <= 1e-10 * cost
                p, r, cost, improved = trial, r_trial, c_trial, True
                damping = max(damping / 10.0, 1e-9)
                break
            damping *= 10.0
        if not improved or done:
            break
    return np.asarray(p)


def fit_fopdt(
    trace: Trace, start: tuple[float, float, float, float], full_scale_v: float = 5.0
) -> tuple[float, float, float, float]:
    """K, T, L and u_dz of one FOPDT behind a dead zone over the whole staircase (K is
    the gain of the dead-zoned output, as the virtual tank's drive gives it)."""

    def residual(q: Array) -> Array:
        y = simulate_fopdt(trace, float(q[0]), float(q[1]), float(q[2]), float(q[3]), full_scale_v)
        return np.asarray(y - trace.level_v)

    lo = np.array([1e-3, 0.5, 0.0, 0.0])
    hi = np.array([100.0, 1e4, 300.0, 0.9 * full_scale_v])
    p = _levenberg(residual, np.array(start), lo, hi)
    return float(p[0]), float(p[1]), float(p[2]), float(p[3])


def fopdt_start_dead_zone(steady: Sequence[tuple[float, float]], full_scale_v: float) -> float:
    """The dead zone a linear tank's settled (u, y) points show: the zero of their line."""
    u = np.array([p[0] for p in steady])
    y = np.array([p[1] for p in steady])
    if u.size < 2 or np.ptp(y) <= 0.0:
        return 0.0
    _slope, zero = np.polyfit(y, u, 1)  # u = zero + slope·y
    return float(min(max(zero, 0.0), 0.9 * full_scale_v))


def sqrt_start(
    steady: Sequence[tuple[float, float]],
    taus: Sequence[tuple[float, float]],
    dead_s: float,
    full_scale_v: float,
) -> SqrtTank:
    """The √h tank from the settled (u, y) points and the per-step (y, T) pairs."""
    u = np.array([p[0] for p in steady])
    root = np.sqrt(np.maximum([p[1] for p in steady], 0.0))
    slope, zero = np.polyfit(root, u, 1)  # u = zero + slope·√y: the dead zone at √y = 0
    dz = float(min(max(zero, 0.0), 0.9 * full_scale_v))
    b = float(np.median([2.0 * math.sqrt(max(y, 1e-6)) / t for y, t in taus]))
    # √y = (a/b)·fs·(u − dz)/(fs − dz)  ⇒  a = b·(fs − dz)/(fs·slope)
    a = b * (full_scale_v - dz) / (full_scale_v * max(slope, 1e-6))
    return SqrtTank(dz, a, b, dead_s, full_scale_v)


def fit_sqrt(trace: Trace, start: SqrtTank) -> SqrtTank:
    """u_dz, a, b, L of the √h tank over the whole staircase."""
    fs = start.full_scale_v

    def tank(q: Array) -> SqrtTank:
        return SqrtTank(float(q[0]), float(q[1]), float(q[2]), float(q[3]), fs)

    def residual(q: Array) -> Array:
        return np.asarray(simulate_sqrt(trace, tank(q)) - trace.level_v)

    p0 = np.array([start.dead_zone_v, start.inflow_per_s, start.outflow_per_s, start.dead_time_s])
    lo = np.array([0.0, 1e-5, 1e-5, 0.0])
    hi = np.array([0.9 * fs, 10.0, 10.0, 300.0])
    return tank(_levenberg(residual, p0, lo, hi))
