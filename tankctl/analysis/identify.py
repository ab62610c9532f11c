"""FOPDT identification from a step response, and the law model it implies.

- Two-point method II (paper Eq 28, docs/experiments.md): K = Δy∞/Δu, T = 1.5·(t63 − t28),
  t_d = t63 − T, with t28/t63 the times at which the response reaches 28.3 % and
  63.2 % of its final change, measured from the step.
- Least squares: K, T, t_d minimising Σ(y − ŷ)² of the FOPDT step response
  ŷ(t) = y0 + K·Δu·(1 − e^{−(t − t_d)/T}) for t > t_d (Levenberg–Marquardt,
  started from the two-point fit).
- The law model θ̈ = −Aθ̇ − Bθ + Cu by the paper's reduction e^{−Ls} ≈ 1/(1 + Ls):
  A = (T + L)/(TL), B = 1/(TL), C = K/(TL). (Eq 32 is exactly this reduction of
  Eq 31; Eq 30 is not that of Eq 29 — docs/laws.md.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tankctl.analysis.metrics import crossing_time, smooth
from tankctl.config import LawModel
from tankctl.core.units import F28, F63


@dataclass(frozen=True)
class Fopdt:
    gain: float
    tau_s: float
    dead_time_s: float


@dataclass(frozen=True)
class Fit:
    method: str
    model: Fopdt
    rms_v: float
    """RMS of the residual over the fitted window (level volts)."""
    rms_pct_of_change: float
    """The same as a percentage of the response's final change."""


def _crossing(t: np.ndarray, y: np.ndarray, level: float) -> float:
    """First time y reaches `level` (rising or falling), interpolated linearly."""
    t_s = crossing_time(t, y, level, rising=bool(y[-1] >= y[0]))
    if t_s is None:
        raise ValueError("the response never reaches the level")
    return t_s


def _after_step(t_s: np.ndarray, y: np.ndarray, t_step_s: float) -> tuple[np.ndarray, np.ndarray]:
    t_s = np.asarray(t_s, dtype=float)
    y = np.asarray(y, dtype=float)
    after = t_s >= t_step_s
    return t_s[after] - t_step_s, y[after]


def two_point(
    t_s: np.ndarray,
    y: np.ndarray,
    du: float,
    *,
    t_step_s: float = 0.0,
    final_window_s: float = 0.0,
    y0: float | None = None,
    smooth_s: float = 0.0,
) -> Fopdt:
    """Fit from a step of size ``du`` at ``t_step_s``; y∞ is the mean over the last
    ``final_window_s`` (the last sample if 0), y0 the value at the step unless given.

    ``smooth_s`` > 0 reads t28 and t63 on a centred moving average: on a noisy signal
    the first crossing of a level is otherwise early (by ~0.5 s for a 0.3 V step with
    2 mV noise, which is 15 % of a 4 s dead time)."""
    t, yy = _after_step(t_s, y, t_step_s)
    if smooth_s > 0.0:
        yy = smooth(t, yy, smooth_s)
    start = float(yy[0]) if y0 is None else y0
    tail = yy[t >= t[-1] - final_window_s] if final_window_s > 0 else yy[-1:]
    change = float(np.mean(tail)) - start
    if du == 0 or change == 0:
        raise ValueError("no step in the data")
    t28 = _crossing(t, yy, start + F28 * change)
    t63 = _crossing(t, yy, start + F63 * change)
    tau = 1.5 * (t63 - t28)
    return Fopdt(gain=change / du, tau_s=tau, dead_time_s=t63 - tau)


def step_response(
    t_s: np.ndarray, model: Fopdt, du: float, y0: float, t_step_s: float
) -> np.ndarray:
    """ŷ(t) of the FOPDT for a step ``du`` at ``t_step_s`` from the steady level ``y0``."""
    x = np.asarray(t_s, dtype=float) - t_step_s - model.dead_time_s
    rise = np.where(x > 0.0, 1.0 - np.exp(-np.maximum(x, 0.0) / model.tau_s), 0.0)
    return y0 + model.gain * du * rise


def least_squares(
    t_s: np.ndarray,
    y: np.ndarray,
    du: float,
    *,
    t_step_s: float = 0.0,
    y0: float | None = None,
    start: Fopdt | None = None,
    iterations: int = 200,
) -> Fopdt:
    """K, T, t_d minimising the squared residual of the step response (y0 held fixed)."""
    t, yy = _after_step(t_s, y, t_step_s)
    ok = np.isfinite(yy)
    t, yy = t[ok], yy[ok]
    base = float(yy[0]) if y0 is None else y0
    if start is None:
        start = two_point(t, yy, du, y0=base)
    p = np.array([start.gain, max(start.tau_s, 1e-3), max(start.dead_time_s, 0.0)])

    def residual(q: np.ndarray) -> np.ndarray:
        model = Fopdt(float(q[0]), float(q[1]), float(q[2]))
        return np.asarray(yy - step_response(t, model, du, base, 0.0))

    def jacobian(q: np.ndarray) -> np.ndarray:
        k, tau, dead = q
        x = t - dead
        live = x > 0.0
        e = np.where(live, np.exp(-np.maximum(x, 0.0) / tau), 1.0)
        jac = np.zeros((len(t), 3))
        jac[:, 0] = du * (1.0 - e)
        jac[:, 1] = np.where(live, -k * du * e * x / tau**2, 0.0)
        jac[:, 2] = np.where(live, -k * du * e / tau, 0.0)
        return jac  # of the model; the residual's is its negative

    cost = float(np.sum(residual(p) ** 2))
    damping = 1e-3
    for _ in range(iterations):
        jac = jacobian(p)
        r = residual(p)
        jtj = jac.T @ jac
        grad = jac.T @ r
        improved = done = False
        while damping < 1e12:
            step = np.linalg.solve(jtj + damping * np.diag(np.diag(jtj) + 1e-12), grad)
            trial = p + step
            trial[1] = max(trial[1], 1e-3)
            trial[2] = max(trial[2], 0.0)
            trial_cost = float(np.sum(residual(trial) ** 2))
            if trial_cost < cost:
                improved = True
                done = cost - trial_cost <= 1e-12 * max(cost, 1e-300)
                p, cost = trial, trial_cost
                damping = max(damping / 10.0, 1e-12)
                break
            damping *= 10.0
        if not improved or done:
            break
    return Fopdt(gain=float(p[0]), tau_s=float(p[1]), dead_time_s=float(p[2]))


def fit_error(
    t_s: np.ndarray, y: np.ndarray, model: Fopdt, du: float, y0: float, t_step_s: float
) -> tuple[float, float]:
    """(RMS residual in volts, the same in % of the model's final change) after the step."""
    t, yy = _after_step(t_s, y, t_step_s)
    ok = np.isfinite(yy)
    r = yy[ok] - step_response(t[ok], model, du, y0, 0.0)
    rms = float(np.sqrt(np.mean(r * r))) if r.size else math.nan
    change = abs(model.gain * du)
    return rms, rms / change * 100.0 if change > 0 else math.nan


def fit_all(
    t_s: np.ndarray,
    y: np.ndarray,
    du: float,
    *,
    t_step_s: float,
    y0: float,
    final_window_s: float = 0.0,
    smooth_s: float = 0.0,
) -> list[Fit]:
    """Both fits of one step response, each with its error."""
    tp = two_point(
        t_s, y, du, t_step_s=t_step_s, final_window_s=final_window_s, y0=y0, smooth_s=smooth_s
    )
    ls = least_squares(t_s, y, du, t_step_s=t_step_s, y0=y0, start=tp)
    fits = []
    for method, model in (("two-point (Eq 28)", tp), ("least squares", ls)):
        rms, rel = fit_error(t_s, y, model, du, y0, t_step_s)
        fits.append(Fit(method, model, rms, rel))
    return fits


def taylor_reduction(model: Fopdt) -> LawModel:
    """A, B, C of θ̈ = −Aθ̇ − Bθ + Cu from K e^{−Ls}/(Ts + 1) with e^{−Ls} ≈ 1/(1 + Ls)."""
    k, tau, dead = model.gain, model.tau_s, model.dead_time_s
    if dead <= 0.0:
        raise ValueError("the reduction needs a dead time > 0 (it divides by T·L)")
    tl = tau * dead
    return LawModel(a=(tau + dead) / tl, b=1.0 / tl, c=k / tl)
