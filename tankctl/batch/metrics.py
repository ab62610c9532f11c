"""Vectorized run metrics over a batch (docs/experiments.md), one value per run.

- Error indices over the run, e = r − θ on the measured level: IAE = Σ|e|·T,
  ISE = Σe²·T (V·s, V²·s; the rectangle rule on the samples).
- Chattering: total variation of u per second, Σ|Δu| / duration (V/s); time at
  either clamp and at u_max (s); the initial time at u_max (from t = 0).
- Per setpoint step, measured from the level at the step up to the next event
  (setpoint change or disturbance start): overshoot % of the step, settling time
  into a ±``band_frac`` band of the step size (default ±2 %), rise 10→90 %.
- Steady state: the largest |e| in the last ``steady_window_s`` before each event
  and before the end, in % of span.
- Per disturbance: peak |e| from its start to the next event, in % of span (%Dev).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tankctl.batch.sim import BatchResult
from tankctl.core.units import SPAN_V

Array = np.ndarray


def v_to_pct(v: Array) -> Array:
    out: Array = v * (100.0 / SPAN_V)
    return out


@dataclass(frozen=True)
class Segment:
    start_k: int
    end_k: int
    """Exclusive."""
    kind: str
    """'step' (a setpoint change) or 'disturbance'."""


def segments(result: BatchResult, disturbance_starts_s: tuple[float, ...] = ()) -> list[Segment]:
    target = result.target_v
    n = target.size
    steps = [0] + [k for k in range(1, n) if target[k] != target[k - 1]]
    dists = [int(np.searchsorted(result.t_s, t - 1e-9)) for t in disturbance_starts_s]
    events = sorted({(k, "step") for k in steps} | {(k, "disturbance") for k in dists if k < n})
    out = []
    for i, (k, kind) in enumerate(events):
        end = events[i + 1][0] if i + 1 < len(events) else n
        if end > k:
            out.append(Segment(k, end, kind))
    return out


def compute(
    result: BatchResult,
    *,
    disturbance_starts_s: tuple[float, ...] = (),
    band_frac: float = 0.02,
    steady_window_s: float = 100.0,
) -> dict[str, Array]:
    """Metrics of every run; needs the ``u_v`` and ``level_v`` columns."""
    dt = result.period_s
    lo, hi = result.limits
    u = result["u_v"]
    theta = result["level_v"]
    target = result.target_v
    e = target[None, :] - theta
    duration = (result.t_s.size - 1) * dt
    at_max = u >= hi
    at_min = u <= lo
    first_off = np.argmin(at_max, axis=1)
    initial_at_max = np.where(at_max.all(axis=1), u.shape[1], first_off) * dt
    m: dict[str, Array] = {
        "iae": np.sum(np.abs(e), axis=1) * dt,
        "ise": np.sum(e * e, axis=1) * dt,
        "tv_per_s": np.sum(np.abs(np.diff(u, axis=1)), axis=1) / duration,
        "clamp_s": np.sum(at_max | at_min, axis=1) * dt,
        "at_max_s": np.sum(at_max, axis=1) * dt,
        "initial_at_max_s": initial_at_max,
    }
    segs = segments(result, disturbance_starts_s)
    window = max(1, round(steady_window_s / dt))
    steady = np.zeros(u.shape[0])
    worst_settle = np.zeros(u.shape[0])
    unsettled = np.zeros(u.shape[0])
    step_no = 0
    dist_no = 0
    for seg in segs:
        a, b = seg.start_k, seg.end_k
        w0 = max(a, b - window)
        steady = np.maximum(steady, np.max(np.abs(e[:, w0:b]), axis=1))
        if seg.kind == "disturbance":
            m[f"dev{dist_no}_pct"] = v_to_pct(np.max(np.abs(e[:, a:b]), axis=1))
            dist_no += 1
            continue
        r_new = target[a]
        start = theta[:, a]
        size = r_new - start
        mag = np.abs(size)
        sign = np.sign(size)
        safe = np.where(mag > 0.0, mag, np.nan)
        y = theta[:, a:b]
        frac = (y - start[:, None]) / np.where(size != 0.0, size, np.nan)[:, None]
        m[f"ov{step_no}_pct"] = np.maximum(
            0.0, np.max((y - r_new) * sign[:, None], axis=1) / safe * 100.0
        )
        outside = np.abs(y - r_new) > band_frac * mag[:, None]
        last_out = b - a - 1 - np.argmax(outside[:, ::-1], axis=1)
        settled = ~outside[:, -1]
        ts = np.where(outside.any(axis=1), (last_out + 1) * dt, 0.0)
        m[f"ts{step_no}_s"] = np.where(settled, ts, np.nan)
        t10 = np.argmax(frac >= 0.1, axis=1)
        t90 = np.argmax(frac >= 0.9, axis=1)
        reached = (frac >= 0.9).any(axis=1)
        m[f"tr{step_no}_s"] = np.where(reached, (t90 - t10) * dt, np.nan)
        worst_settle = np.maximum(worst_settle, np.where(settled, ts, (b - a) * dt))
        unsettled += ~settled
        step_no += 1
    m["steady_dev_pct"] = v_to_pct(steady)
    m["unsettled_steps"] = unsettled
    m["worst_settle_s"] = worst_settle
    m["tripped"] = result.tripped.astype(float)
    m["unmodelled"] = result.unmodelled.astype(float)
    return m


def disturbance_starts(profile: object) -> tuple[float, ...]:
    """Start times of a profile's measurement offsets and loads (each starts a segment)."""
    dists = getattr(profile, "disturbances", ()) or ()
    loads = getattr(profile, "loads", ()) or ()
    return tuple(sorted({d.t_s for d in dists} | {d.t_s for d in loads}))
