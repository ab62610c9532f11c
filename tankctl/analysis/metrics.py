"""Metrics of one run on numpy arrays (docs/experiments.md). Pure functions, no I/O.

Levels and setpoints are percent of span, errors and outputs volts, times
seconds. Sampled signals are taken as held between samples (zero-order hold):
an integral is Σ f_k·(t_{k+1} − t_k).

- Step metrics are measured from the level at the step, not from zero: rise
  time 10 → 90 % of the step, settling time into a band of ±2 % of the step
  size around the target (it must stay there ``hold_s`` before the window
  ends, or the step did not settle and the result is None), overshoot in % of
  the step.
- A disturbance: the peak deviation of the level from the setpoint, % of span
  (the paper's "%Dev").
- Error indices over the run: IAE = ∫|e|dt (V·s), ISE = ∫e²dt (V²·s),
  MSE = mean e² over samples (V²).
- Chattering on u: half peak-to-peak over a stated steady window, total
  variation per second, the first stretch at u_max, time at either clamp.
- Loop timing: lateness/cycle/law percentiles and deadlines missed (k gaps).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

RISE_FROM = 0.1
RISE_TO = 0.9
SETTLING_BAND = 0.02
"""Settling band: ±2 % of the step size."""
HOLD_S = 30.0
"""A step counts as settled only if it stays in the band this long before the window ends."""


class _Dict:
    def to_dict(self) -> dict[str, Any]:
        return asdict(self)  # type: ignore[call-overload, no-any-return]


def smooth(t: np.ndarray, y: np.ndarray, window_s: float) -> np.ndarray:
    """Centred moving average over ``window_s`` (NaN samples ignored; shorter at the ends).

    For the band tests on a noisy, quantized level: a 12-bit LSB is 0.1 % of span and
    the ±2 % band of a 10 % step is only ±0.2 %.
    """
    y = np.asarray(y, dtype=float)
    if window_s <= 0.0 or len(y) < 3:
        return y
    dt = float(np.median(np.diff(t)))
    half = round(window_s / dt / 2.0)
    if half < 1:
        return y
    ok = np.isfinite(y)
    csum = np.concatenate(([0.0], np.cumsum(np.where(ok, y, 0.0))))
    ccount = np.concatenate(([0], np.cumsum(ok)))
    idx = np.arange(len(y))
    lo = np.clip(idx - half, 0, len(y))
    hi = np.clip(idx + half + 1, 0, len(y))
    count = ccount[hi] - ccount[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        out = (csum[hi] - csum[lo]) / count
    return np.where(count > 0, out, np.nan)


def crossing_time(t: np.ndarray, y: np.ndarray, level: float, rising: bool) -> float | None:
    """First time ``y`` reaches ``level`` (from below if rising), interpolated; None if never."""
    reached = y >= level if rising else y <= level
    if not reached.any():
        return None
    i = int(np.argmax(reached))
    if i == 0:
        return float(t[0])
    t0, t1, y0, y1 = float(t[i - 1]), float(t[i]), float(y[i - 1]), float(y[i])
    if not (math.isfinite(y0) and y1 != y0):
        return t1
    return t0 + (level - y0) * (t1 - t0) / (y1 - y0)


def _window(t: np.ndarray, start_s: float, end_s: float | None) -> np.ndarray:
    mask = t >= start_s - 1e-9
    if end_s is not None:
        mask &= t < end_s - 1e-9
    return mask


@dataclass(frozen=True)
class StepMetrics(_Dict):
    t_step_s: float
    end_s: float
    """End of the window analysed (the next step or disturbance, or the end of the run)."""
    level_at_step_pct: float
    target_pct: float
    size_pct: float
    rise_time_s: float | None
    """10 → 90 % of the step; None if the level never got to 90 %."""
    settling_time_s: float | None
    """Into ±band_pct around the target for good; None: not settled."""
    band_pct: float
    """Half-width of the settling band, % of span (2 % of |size_pct|)."""
    overshoot_pct: float
    """Largest excursion past the target, % of the step size (0 if none)."""
    peak_pct: float
    """Extreme level in the direction of the step."""
    final_pct: float
    """Mean level over the last 10 % of the window."""


def step_metrics(
    t: np.ndarray,
    level_pct: np.ndarray,
    *,
    t_step_s: float,
    target_pct: float,
    end_s: float | None = None,
    band_frac: float = SETTLING_BAND,
    hold_s: float = HOLD_S,
    smooth_s: float = 0.0,
) -> StepMetrics:
    """Metrics of the step to ``target_pct`` at ``t_step_s``, on ``[t_step_s, end_s)``."""
    t = np.asarray(t, dtype=float)
    mask = _window(t, t_step_s, end_s)
    if mask.sum() < 2:
        raise ValueError(f"no samples after the step at {t_step_s:g} s")
    # Smoothed inside the window only: what comes after (a disturbance) must not leak in.
    tw = t[mask]
    y_raw = np.asarray(level_pct, dtype=float)
    yw = smooth(tw, y_raw[mask], smooth_s)
    known = np.isfinite(y_raw[mask])  # NaN: no valid reading (a sensor fault), skipped
    tw, yw = tw[known], yw[known]
    if len(tw) < 2:
        raise ValueError(f"no valid samples after the step at {t_step_s:g} s")
    # The level at the step: the samples up to and including it (half the smoothing window
    # back), never after it, so a fast response does not move the starting point.
    before = y_raw[(t <= t_step_s + 1e-9) & (t >= t_step_s - smooth_s / 2.0 - 1e-9)]
    before = before[np.isfinite(before)]
    y0 = float(np.mean(before)) if before.size else float(yw[0])
    size = target_pct - y0
    if size == 0.0 or not math.isfinite(size):
        raise ValueError(f"no step at {t_step_s:g} s (level already at the target)")
    rising = size > 0
    direction = 1.0 if rising else -1.0
    t_end = float(tw[-1])

    rise: float | None = None
    t10 = crossing_time(tw, yw, y0 + RISE_FROM * size, rising)
    if t10 is not None:
        after = tw >= t10
        t90 = crossing_time(tw[after], yw[after], y0 + RISE_TO * size, rising)
        rise = None if t90 is None else t90 - t10

    band = band_frac * abs(size)
    distance = np.abs(yw - target_pct) - band  # <= 0 inside the band
    settling: float | None = None
    if distance[-1] <= 0.0:
        outside = np.flatnonzero(~(distance <= 0.0))  # NaN counts as outside
        if len(outside) == 0:
            t_in = float(tw[0])
        else:
            i = int(outside[-1])
            d0, d1 = float(distance[i]), float(distance[i + 1])
            frac = d0 / (d0 - d1) if math.isfinite(d0) and d0 != d1 else 1.0
            t_in = float(tw[i] + frac * (tw[i + 1] - tw[i]))
        if t_end - t_in >= hold_s:
            settling = t_in - t_step_s

    excess = (yw - target_pct) * direction
    peak_excess = float(np.nanmax(excess))
    tail = yw[tw >= t_end - 0.1 * (t_end - float(tw[0]))]
    return StepMetrics(
        t_step_s=t_step_s,
        end_s=t_end,
        level_at_step_pct=y0,
        target_pct=target_pct,
        size_pct=size,
        rise_time_s=rise,
        settling_time_s=settling,
        band_pct=band,
        overshoot_pct=max(0.0, peak_excess) / abs(size) * 100.0,
        peak_pct=target_pct + direction * peak_excess,
        final_pct=float(np.nanmean(tail)),
    )


@dataclass(frozen=True)
class DisturbanceMetrics(_Dict):
    t_start_s: float
    duration_s: float
    end_s: float
    peak_deviation_pct: float
    """level − setpoint at its largest magnitude after the disturbance starts, % of span."""
    t_peak_s: float
    before_pct: float
    """Largest |level − setpoint| in a window before the disturbance (what the loop did
    anyway: a limit cycle shows here, not only in the peak); NaN without that window."""


def disturbance_metrics(
    t: np.ndarray,
    level_pct: np.ndarray,
    setpoint_pct: np.ndarray,
    *,
    t_start_s: float,
    duration_s: float,
    end_s: float | None = None,
    before_from_s: float | None = None,
    smooth_s: float = 0.0,
) -> DisturbanceMetrics:
    """Peak deviation on ``[t_start_s, end_s)``; ``before`` on ``[before_from_s, t_start_s)``."""
    t = np.asarray(t, dtype=float)
    dev = np.asarray(level_pct, dtype=float) - np.asarray(setpoint_pct, dtype=float)
    mask = _window(t, t_start_s, end_s)
    if not mask.any():
        raise ValueError(f"no samples after the disturbance at {t_start_s:g} s")
    tw = t[mask]
    dw = smooth(tw, dev[mask], smooth_s)
    i = int(np.nanargmax(np.abs(dw)))
    pre = _window(t, before_from_s, t_start_s) if before_from_s is not None else None
    before = smooth(t[pre], dev[pre], smooth_s) if pre is not None else np.zeros(0)
    return DisturbanceMetrics(
        t_start_s=t_start_s,
        duration_s=duration_s,
        end_s=float(tw[-1]),
        peak_deviation_pct=float(dw[i]),
        t_peak_s=float(tw[i]),
        before_pct=float(np.nanmax(np.abs(before))) if before.size else math.nan,
    )


def hold_intervals(t: np.ndarray) -> np.ndarray:
    """How long each sample is held: t_{k+1} − t_k, and 0 for the last one."""
    t = np.asarray(t, dtype=float)
    return np.append(np.diff(t), 0.0) if len(t) else t


@dataclass(frozen=True)
class ErrorIndices(_Dict):
    iae_v_s: float
    ise_v2_s: float
    mse_v2: float
    duration_s: float
    samples: int


def error_indices(t: np.ndarray, e_v: np.ndarray) -> ErrorIndices:
    """IAE = Σ|e_k|·dt_k, ISE = Σe_k²·dt_k, MSE = mean e_k²; samples without an error
    (NaN: a sensor fault) are left out."""
    e = np.asarray(e_v, dtype=float)
    dt = hold_intervals(t)
    ok = np.isfinite(e)
    e_ok, dt_ok = e[ok], dt[ok]
    return ErrorIndices(
        iae_v_s=float(np.sum(np.abs(e_ok) * dt_ok)),
        ise_v2_s=float(np.sum(e_ok * e_ok * dt_ok)),
        mse_v2=float(np.mean(e_ok * e_ok)) if e_ok.size else math.nan,
        duration_s=float(np.sum(dt_ok)),
        samples=int(ok.sum()),
    )


@dataclass(frozen=True)
class Chattering(_Dict):
    window_start_s: float
    window_end_s: float
    """The window is [start, end)."""
    amplitude_v: float | None
    """Half peak-to-peak of u over the window (the paper's ±x V)."""
    centre_v: float | None
    """Middle of the band u swings in over the window."""
    window_tv_v_per_s: float | None
    """Total variation of u per second over the window."""
    tv_v_per_s: float
    """Total variation of u per second over the whole run."""
    initial_at_max_s: float | None
    """Length of the first stretch at u_max (the paper's "initial period at 5 V");
    None if u never reaches u_max."""
    initial_at_max_from_s: float | None
    at_min_s: float
    at_max_s: float
    run_s: float


def _total_variation_per_s(t: np.ndarray, u: np.ndarray) -> float:
    u = u[np.isfinite(u)]
    span = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    return float(np.sum(np.abs(np.diff(u)))) / span if span > 0 else 0.0


def chattering(
    t: np.ndarray,
    u_v: np.ndarray,
    *,
    window_s: tuple[float, float],
    u_min_v: float = 0.0,
    u_max_v: float = 5.0,
    tol_v: float = 1e-6,
) -> Chattering:
    t = np.asarray(t, dtype=float)
    u = np.asarray(u_v, dtype=float)
    a, b = window_s
    win = _window(t, a, b)
    uw = u[win]
    amplitude = centre = win_tv = None
    if uw.size:
        hi, lo = float(np.nanmax(uw)), float(np.nanmin(uw))
        amplitude, centre = (hi - lo) / 2.0, (hi + lo) / 2.0
        win_tv = _total_variation_per_s(t[win], uw)
    at_max = u >= u_max_v - tol_v
    at_min = u <= u_min_v + tol_v
    dt = hold_intervals(t)
    first: float | None = None
    length: float | None = None
    if at_max.any():
        i = int(np.argmax(at_max))
        leave = np.flatnonzero(~at_max[i:])
        j = i + int(leave[0]) if len(leave) else len(t) - 1
        first, length = float(t[i]), float(t[j] - t[i])
    return Chattering(
        window_start_s=a,
        window_end_s=b,
        amplitude_v=amplitude,
        centre_v=centre,
        window_tv_v_per_s=win_tv,
        tv_v_per_s=_total_variation_per_s(t, u),
        initial_at_max_s=length,
        initial_at_max_from_s=first,
        at_min_s=float(np.sum(dt[at_min])),
        at_max_s=float(np.sum(dt[at_max])),
        run_s=float(t[-1] - t[0]) if len(t) > 1 else 0.0,
    )


@dataclass(frozen=True)
class Percentiles(_Dict):
    p50: float | None
    p99: float | None
    max: float | None


def percentiles(x: np.ndarray) -> Percentiles:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if not x.size:
        return Percentiles(None, None, None)
    p50, p99 = np.percentile(x, [50, 99])
    return Percentiles(float(p50), float(p99), float(x.max()))


@dataclass(frozen=True)
class LoopTiming(_Dict):
    samples: int
    misses: int
    """Deadlines missed: counted by the loop (its overrun events); without them (arrays,
    not a log) the gaps in the cycle index k."""
    lateness_us: Percentiles
    cycle_us: Percentiles
    law_us: Percentiles
    dropped: int | None
    """Samples dropped from the log queue (from the last stats record), if known."""
    lost: int | None = None
    """Samples the loop made that a dead log writer never wrote (its fault event), if known."""


def loop_timing(
    k: np.ndarray,
    lateness_us: np.ndarray,
    cycle_us: np.ndarray,
    law_us: np.ndarray,
    dropped: int | None = None,
    *,
    misses: int | None = None,
    lost: int | None = None,
) -> LoopTiming:
    """``misses``: the loop's own count (a log's overrun events). A gap in k is a missed
    deadline only when nothing else explains it: a dropped sample leaves one too."""
    k = np.asarray(k, dtype=np.int64)
    if misses is None:
        gaps = np.diff(k) - 1 if len(k) > 1 else np.zeros(0, dtype=np.int64)
        misses = int(np.sum(gaps[gaps > 0]))
    return LoopTiming(
        samples=len(k),
        misses=misses,
        lateness_us=percentiles(lateness_us),
        cycle_us=percentiles(cycle_us),
        law_us=percentiles(law_us),
        dropped=dropped,
        lost=lost,
    )
