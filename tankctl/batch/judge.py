"""What a lab engineer judges a run by, over a batch (docs/control.md, "the specification").

Every figure is against the operator's target (the setpoint schedule), not the
setpoint path a law sees, so a setpoint filter pays for its delay here:

- ``iae_target``: Σ|target − θ|·T over the whole run (V·s).
- per step i (a target change, up to the next event): ``ov{i}_pct`` overshoot in %
  of the step, ``ts{i}_s`` settling into ±2 % of the step (NaN: never), both on the
  level smoothed over 1 s (centred, inside the window), as ``tankctl analyze``.
- ``tv_per_s``: Σ|Δu| / duration (V/s).
- per load step j: ``rec{j}_s`` the time from its start until the smoothed level is
  back within ±``load_band_pct`` of the target for the rest of its window (NaN: never).
- ``steady_pct``: the largest |5 s mean of e| in the last 100 s before each event and
  the end (% of span).
- ``cycle_pct``: half peak-to-peak of the level over the last ``cycle_window_s`` of
  the run, or the largest over ``cycle_windows_s`` (% of span), raw samples (noise and
  12-bit steps included).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tankctl.batch.sim import BatchResult
from tankctl.core.units import SPAN_V

Array = np.ndarray
PCT_PER_V = 100.0 / SPAN_V


def moving_mean(y: Array, half: int) -> Array:
    """Centred moving average along axis 1 over 2·half + 1 samples (shorter at the ends)."""
    if half < 1:
        return y
    n = y.shape[1]
    csum = np.concatenate((np.zeros((y.shape[0], 1)), np.cumsum(y, axis=1)), axis=1)
    idx = np.arange(n)
    lo = np.clip(idx - half, 0, n)
    hi = np.clip(idx + half + 1, 0, n)
    out: Array = (csum[:, hi] - csum[:, lo]) / (hi - lo)
    return out


def judge(
    result: BatchResult,
    *,
    load_starts_s: Sequence[float] = (),
    offset_starts_s: Sequence[float] = (),
    band_frac: float = 0.02,
    smooth_s: float = 1.0,
    load_band_pct: float = 0.2,
    steady_mean_s: float = 5.0,
    steady_window_s: float = 100.0,
    cycle_window_s: float = 200.0,
    cycle_windows_s: Sequence[tuple[float, float]] | None = None,
) -> dict[str, Array]:
    """The figures above for every run; needs the ``u_v`` and ``level_v`` columns."""
    dt = result.period_s
    u, theta, target = result["u_v"], result["level_v"], result.target_v
    n = target.size
    e = target[None, :] - theta
    duration = (n - 1) * dt
    out: dict[str, Array] = {
        "iae_target": np.sum(np.abs(e), axis=1) * dt,
        "tv_per_s": np.sum(np.abs(np.diff(u, axis=1)), axis=1) / duration,
    }
    steps = [0] + [k for k in range(1, n) if target[k] != target[k - 1]]
    loads = [int(np.searchsorted(result.t_s, t - 1e-9)) for t in load_starts_s]
    offsets = [int(np.searchsorted(result.t_s, t - 1e-9)) for t in offset_starts_s]
    events = sorted(
        {(k, "step") for k in steps}
        | {(k, "load") for k in loads if k < n}
        | {(k, "offset") for k in offsets if k < n}
    )
    half = round(smooth_s / dt / 2.0)
    mean_half = round(steady_mean_s / dt / 2.0)
    steady = np.zeros(theta.shape[0])
    window = max(1, round(steady_window_s / dt))
    step_no = load_no = 0
    for i, (a, kind) in enumerate(events):
        b = events[i + 1][0] if i + 1 < len(events) else n
        if b <= a:
            continue
        w0 = max(a, b - window)
        if kind != "offset":  # the reading is offset: not the loop's steady state
            e_mean = moving_mean(e[:, w0:b], mean_half)
            steady = np.maximum(steady, np.max(np.abs(e_mean), axis=1) * PCT_PER_V)
        y = moving_mean(theta[:, a:b], half)
        r_new = target[a]
        if kind == "load":
            inside = np.abs(y - r_new) * PCT_PER_V <= load_band_pct
            last_out = np.where(
                inside.all(axis=1), -1, b - a - 1 - np.argmax(~inside[:, ::-1], axis=1)
            )
            out[f"rec{load_no}_s"] = np.where(inside[:, -1], (last_out + 1) * dt, np.nan)
            out[f"loaddev{load_no}_pct"] = np.max(np.abs(y - r_new), axis=1) * PCT_PER_V
            load_no += 1
            continue
        if kind == "offset":
            continue
        # The level at the step: the raw samples up to it (half a smoothing window back).
        start = np.mean(theta[:, max(0, a - half) : a + 1], axis=1)
        size = r_new - start
        mag = np.abs(size)
        safe = np.where(mag > 0.0, mag, np.nan)
        sign = np.sign(size)
        out[f"ov{step_no}_pct"] = np.maximum(
            0.0, np.max((y - r_new) * sign[:, None], axis=1) / safe * 100.0
        )
        outside = np.abs(y - r_new) > band_frac * mag[:, None]
        last_out = b - a - 1 - np.argmax(outside[:, ::-1], axis=1)
        ts = np.where(outside.any(axis=1), (last_out + 1) * dt, 0.0)
        out[f"ts{step_no}_s"] = np.where(outside[:, -1], np.nan, ts)
        step_no += 1
    out["steady_pct"] = steady
    if cycle_windows_s is None:
        cycle_windows_s = (((n - 1) * dt - cycle_window_s, math.inf),)
    cycle = np.zeros(theta.shape[0])
    for t0, t1 in cycle_windows_s:
        part = theta[:, (result.t_s >= t0 - 1e-9) & (result.t_s <= t1 + 1e-9)]
        if part.shape[1]:
            cycle = np.maximum(cycle, (part.max(axis=1) - part.min(axis=1)) / 2.0 * PCT_PER_V)
    out["cycle_pct"] = cycle
    return out
