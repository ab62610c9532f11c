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
constant 2·√y/b gives b from the per-step FOPDTs.

Both models have a VFD ramp between the output and the dead zone: the applied voltage
slews at most 1/``ramp_s_per_v`` volts per second (0: no ramp). A ramp delays a step
by about half its travel, |Δu|·ramp_s_per_v/2, so it trades off against L; the fits
are staged (``fit_with_ramp``): without a ramp, then from the best L and ramp on a grid.
A ramp the staircase cannot resolve is reported as none.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

FIT_DT_S = 0.5
"""The fits' integration step (s); both models' time constants are tens of seconds."""

MIN_RAMP_S_PER_V = 0.05
"""The grid's "no ramp" (20 V/s: within one grid step on any step)."""
MAX_RAMP_S_PER_V = 50.0
"""The slowest ramp a fit considers (0.02 V/s)."""
SUBSAMPLES = 4
"""Points per grid step at which a ramped output is averaged."""
VISIBLE_RAMP_S_PER_V = 2.0 * FIT_DT_S
"""A fitted ramp is reported only if 1 V takes at least two grid steps (≤ 1 V/s)."""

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
    ramp_s_per_v: float = 0.0
    """The VFD ramp: seconds per volt of the applied voltage's slew (0: none)."""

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


def _applied(trace: Trace, dead_s: float, ramp_s_per_v: float) -> Array:
    """The applied voltage behind the dead time and a ramp of ``ramp_s_per_v`` (0: the
    delayed output itself), held over each grid point.

    The ramp is followed in continuous time: each change of the held output, L later,
    starts a slew at 1/``ramp_s_per_v`` V/s toward it, a piecewise-linear a(t) whose
    knots move with L and the ramp (on the grid alone, L's fraction of a step would be
    lost in the slew and the fit could not move it). Each grid point holds the mean of
    a(t) over the step that follows it (``SUBSAMPLES`` points), the input the
    simulations hold over that step."""
    if ramp_s_per_v <= 0.0:
        return _delayed(trace, dead_s)
    t, u = trace.t_s, trace.u_v
    changes = np.flatnonzero(np.diff(u)) + 1
    # A change seen at grid point j happened within the step before it: midway.
    starts = (t[changes] - 0.5 * FIT_DT_S + dead_s).tolist()
    targets = u[changes].tolist()
    a = float(u[0])
    knot_t, knot_v = [float(t[0]) - FIT_DT_S], [a]
    for i, (c, target) in enumerate(zip(starts, targets, strict=True)):
        knot_t.append(c)
        knot_v.append(a)
        reach = c + abs(target - a) * ramp_s_per_v
        after = starts[i + 1] if i + 1 < len(starts) else math.inf
        if reach <= after:
            knot_t.append(reach)
            knot_v.append(target)
            a = target
        else:  # the next change comes first: where the slew is then
            a += math.copysign((after - c) / ramp_s_per_v, target - a)
    offsets = (np.arange(SUBSAMPLES) + 0.5) / SUBSAMPLES * FIT_DT_S
    held = np.interp(t[:, None] + offsets, knot_t, knot_v)
    return np.asarray(held.mean(axis=1))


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
    ramp_s_per_v: float = 0.0,
) -> Array:
    applied = _applied(trace, dead_s, ramp_s_per_v)
    u = gain * _zone_fs(applied, dead_zone_v, full_scale_v)
    decay = math.exp(-FIT_DT_S / max(tau_s, 1e-3))
    y = np.empty_like(u)
    y[0] = level = float(trace.level_v[0])
    for k in range(1, len(u)):
        level = u[k - 1] + (level - u[k - 1]) * decay
        y[k] = level
    return np.asarray(y)


def simulate_sqrt(trace: Trace, tank: SqrtTank) -> Array:
    applied = _applied(trace, tank.dead_time_s, tank.ramp_s_per_v)
    q = (tank.inflow_per_s * _zone(applied, tank)).tolist()
    b, h = tank.outflow_per_s, FIT_DT_S / 2.0
    hb, sqrt = 0.5 * h * b, math.sqrt  # locals: this loop is most of a fit's time
    out = [0.0] * len(q)
    out[0] = level = max(float(trace.level_v[0]), 0.0)
    for k in range(1, len(q)):  # two midpoint substeps per grid step
        qk = q[k - 1]
        for _ in range(2):
            mid = level + 0.5 * h * qk - hb * sqrt(level)
            level += h * qk - h * b * sqrt(mid if mid > 0.0 else 0.0)
            if level < 0.0:
                level = 0.0
        out[k] = level
    return np.asarray(out)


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


RAMP_GRID_S_PER_V = (MIN_RAMP_S_PER_V, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)
"""The ramps the fits' grid tries (none to 1/16 V/s)."""
DEAD_GRID = 9
"""... at this many dead times from 0 to the longest per-step one."""


def fit_with_ramp(
    residual: Callable[[Array], Array],
    p0: Array,
    lo: Array,
    hi: Array,
    dead_index: int,
    max_dead_s: float,
) -> tuple[Array, Array | None]:
    """Least squares of parameters whose last is the ramp (s/V), in three stages: the
    fit without a ramp; from its other parameters, the dead time (at ``dead_index``)
    and ramp that fit best on a grid; the fit of all from there. The ramp and L trade
    off against each other (both delay a step), and from a poor pair the least squares
    end in a local minimum. Returns the first fit (its L holds the ramp: a linear
    model's effective dead time) and the last if its ramp is one the staircase
    resolves (``VISIBLE_RAMP_S_PER_V``) and it fits better (else None)."""

    def cost(q: Array) -> float:
        r = residual(q)
        return float(r @ r)

    without = np.append(
        _levenberg(lambda q: residual(np.append(q, 0.0)), p0[:-1], lo[:-1], hi[:-1]), 0.0
    )
    best, best_cost = without, math.inf
    for dead in np.linspace(0.0, max(max_dead_s, 1.0), DEAD_GRID):
        for ramp in RAMP_GRID_S_PER_V:
            q = without.copy()
            q[dead_index], q[-1] = dead, ramp
            q = np.clip(q, lo, hi)
            c = cost(q)
            if c < best_cost:
                best, best_cost = q, c
    with_ramp = _levenberg(residual, best, lo, hi)
    seen = with_ramp[-1] >= VISIBLE_RAMP_S_PER_V and cost(with_ramp) < cost(without)
    return without, (with_ramp if seen else None)


Params = tuple[float, float, float, float, float]
"""K, T, L, u_dz and the ramp (s/V) of an FOPDT behind a dead zone and a ramp."""


def fit_fopdt(
    trace: Trace,
    start: tuple[float, float, float, float],
    full_scale_v: float = 5.0,
    max_dead_s: float = 20.0,
) -> tuple[Params, Params | None]:
    """One FOPDT behind a dead zone over the whole staircase (K is the gain of the
    dead-zoned output, as the virtual tank's drive gives it), from ``start`` (K, T, L,
    u_dz): without a ramp (its L holds the ramp's delay) and, where the staircase shows
    one, with the ramp apart (``fit_with_ramp``; L up to ``max_dead_s`` tried)."""

    def residual(q: Array) -> Array:
        y = simulate_fopdt(
            trace, float(q[0]), float(q[1]), float(q[2]), float(q[3]), full_scale_v, float(q[4])
        )
        return np.asarray(y - trace.level_v)

    lo = np.array([1e-3, 0.5, 0.0, 0.0, 0.0])
    hi = np.array([100.0, 1e4, 300.0, 0.9 * full_scale_v, MAX_RAMP_S_PER_V])
    folded, apart = fit_with_ramp(residual, np.array([*start, 0.0]), lo, hi, 2, max_dead_s)

    def params(p: Array) -> Params:
        return float(p[0]), float(p[1]), float(p[2]), float(p[3]), float(p[4])

    return params(folded), None if apart is None else params(apart)


def ramp_v_per_s(ramp_s_per_v: float) -> float:
    """A fitted ramp in V/s (0: none)."""
    return 1.0 / ramp_s_per_v if ramp_s_per_v > 0.0 else 0.0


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


def fit_sqrt(trace: Trace, start: SqrtTank, max_dead_s: float = 20.0) -> SqrtTank:
    """u_dz, a, b, L and the ramp of the √h tank over the whole staircase, from
    ``start`` (``fit_with_ramp``): with the ramp apart where the staircase shows one,
    else without (ramp 0, its L holding what little ramp there is)."""
    fs = start.full_scale_v

    def tank(q: Array) -> SqrtTank:
        return SqrtTank(float(q[0]), float(q[1]), float(q[2]), float(q[3]), fs, float(q[4]))

    def residual(q: Array) -> Array:
        return np.asarray(simulate_sqrt(trace, tank(q)) - trace.level_v)

    p0 = np.array(
        [
            start.dead_zone_v,
            start.inflow_per_s,
            start.outflow_per_s,
            start.dead_time_s,
            start.ramp_s_per_v,
        ]
    )
    lo = np.array([0.0, 1e-5, 1e-5, 0.0, 0.0])
    hi = np.array([0.9 * fs, 10.0, 10.0, 300.0, MAX_RAMP_S_PER_V])
    folded, apart = fit_with_ramp(residual, p0, lo, hi, 3, max_dead_s)
    return tank(folded if apart is None else apart)
