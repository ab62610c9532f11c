"""The commissioning specification judged per step of a setpoint staircase
(docs/commissioning.md, "Tune judged per step"): for each setpoint step the local model
is the staircase model file's operating point there (its per-point table), and the
step must

- overshoot at most ``OVERSHOOT_PCT`` of the step,
- settle (±2 % of the step) within T_i + 6·t_d,i of that local model plus the ramp's
  travel, |Δu| / ramp rate, with Δu the change of the steady output between the two
  levels (interpolated in the table's settled points),
- hold within ±``STEADY_PCT`` of span at its end, with no limit cycle above
  ±``CYCLE_PCT`` (half peak-to-peak, raw level, last ``CYCLE_WINDOW_S`` of the step).

``tune --plants MODEL`` on a staircase model file searches on such a staircase
(``staircase_profile``: the model's own operating levels) with these limits as
penalties (``spec_cost``) and prints ``spec_rows`` after the search.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tankctl.analysis.model_file import ModelFile, OperatingPoint
from tankctl.batch.sim import BatchResult
from tankctl.config import Profile, SetpointChange
from tankctl.core.units import SPAN_V

OVERSHOOT_PCT = 5.0
STEADY_PCT = 0.5
CYCLE_PCT = 0.5
CYCLE_WINDOW_S = 100.0
"""The tuning staircase's windows: steady and limit cycle over the last 100 s of each
step (a run judged afterwards may use longer holds and windows: ``step_holds``)."""
SETTLE_DEAD_TIMES = 6.0
"""Settling limit: T + this many dead times of the local model (plus the ramp)."""
PCT_PER_V = 100.0 / SPAN_V
LEVEL_TOLERANCE_PCT = 1.0
"""A level within this of an operating point's range is in it (the table's levels are
means over noise; a setpoint typed as 19.7 % is the step that settled at 19.69 %)."""
MIN_LEVEL_PCT = 10.0
"""Operating points below this level (an almost empty tank) are not setpoints."""
TAIL_S = 120.0
"""Each step of the tuning staircase is held its settling limit plus this long (the
windows above, and 20 s for a step that settles just before its limit): the batch's
cost is per cycle, so the staircase is as short as the judging allows."""


@dataclass(frozen=True)
class StepLimit:
    """One setpoint step and its limits, from the local model."""

    t_s: float
    from_pct: float
    to_pct: float
    point: int
    """Index of the operating point in the model file's table."""
    tau_s: float
    dead_time_s: float
    travel_s: float
    """|Δu| / ramp rate (0 without a ramp)."""

    @property
    def settle_limit_s(self) -> float:
        return self.tau_s + SETTLE_DEAD_TIMES * self.dead_time_s + self.travel_s


def local_point(points: Sequence[OperatingPoint], from_pct: float, to_pct: float) -> int:
    """The operating point that models the end of a step to ``to_pct``: of those whose
    level range holds the target (stepping the same way, if any does), the one that
    settled nearest it; if none holds it, the nearest range."""

    def span(p: OperatingPoint) -> tuple[float, float]:
        # Widened by the settled band: a setpoint at a step's settled level is in it.
        a, b = p.y0_v * PCT_PER_V, p.y1_v * PCT_PER_V
        return min(a, b) - LEVEL_TOLERANCE_PCT, max(a, b) + LEVEL_TOLERANCE_PCT

    up = to_pct > from_pct
    holding = [i for i, p in enumerate(points) if span(p)[0] <= to_pct <= span(p)[1]]
    same = [i for i in holding if (points[i].u1_v > points[i].u0_v) == up]
    if same or holding:
        return min(same or holding, key=lambda i: abs(points[i].y1_v * PCT_PER_V - to_pct))

    def distance(i: int) -> float:
        lo, hi = span(points[i])
        return max(lo - to_pct, to_pct - hi, 0.0)

    return min(range(len(points)), key=distance)


def steady_output_v(points: Sequence[OperatingPoint], level_pct: float) -> float:
    """The steady output at a level, linear between the table's settled points (u1, y1)
    and beyond them along the end segments."""
    pairs = sorted({(p.y1_v * PCT_PER_V, p.u1_v) for p in points})
    y = np.array([a for a, _ in pairs])
    u = np.array([b for _, b in pairs])
    if y.size == 1:
        return float(u[0] * level_pct / y[0]) if y[0] > 0.0 else float(u[0])
    if level_pct < y[0]:
        return float(u[0] + (level_pct - y[0]) * (u[1] - u[0]) / (y[1] - y[0]))
    if level_pct > y[-1]:
        return float(u[-1] + (level_pct - y[-1]) * (u[-1] - u[-2]) / (y[-1] - y[-2]))
    return float(np.interp(level_pct, y, u))


def step_limits(
    mf: ModelFile, setpoints: Sequence[tuple[float, float]], ramp_v_per_s: float = 0.0
) -> list[StepLimit]:
    """The limits of each step of ``setpoints`` ((t_s, pct), from an empty tank)."""
    out = []
    level = 0.0
    for t_s, pct in setpoints:
        i = local_point(mf.points, level, pct)
        p = mf.points[i]
        # From an empty tank the drive starts at 0 V (below any dead zone).
        u_from = 0.0 if level <= 0.0 else steady_output_v(mf.points, level)
        du = abs(steady_output_v(mf.points, pct) - u_from)
        travel = du / ramp_v_per_s if ramp_v_per_s > 0.0 else 0.0
        out.append(StepLimit(t_s, level, pct, i, p.tau_s, p.dead_time_s, travel))
        level = pct
    return out


def operating_levels(mf: ModelFile) -> list[float]:
    """The model's settled levels in staircase order (% of span), those below
    ``MIN_LEVEL_PCT`` left out."""
    out: list[float] = []
    for p in mf.points:
        pct = p.y1_v * PCT_PER_V
        if pct >= MIN_LEVEL_PCT and (not out or abs(pct - out[-1]) >= 1.0):
            out.append(pct)
    return out


def staircase_profile(
    mf: ModelFile, levels: Sequence[float] | None = None, ramp_v_per_s: float = 0.0
) -> tuple[Profile, list[StepLimit]]:
    """A setpoint staircase through ``levels`` (default the model's operating levels),
    each held its settling limit plus ``TAIL_S``, and its limits."""
    chosen = list(levels) if levels else operating_levels(mf)
    if not chosen:
        raise ValueError(f"no operating point above {MIN_LEVEL_PCT:g} % to step to")
    t, setpoints = 0.0, []
    for lim in step_limits(mf, [(0.0, pct) for pct in chosen], ramp_v_per_s):
        setpoints.append((t, lim.to_pct))
        t += round(lim.settle_limit_s + TAIL_S)
    profile = Profile(
        name="model-staircase",
        description="setpoint staircase through the model file's operating points",
        duration_s=t,
        setpoints=tuple(SetpointChange(t_s=a, pct=b) for a, b in setpoints),
    )
    return profile, step_limits(mf, setpoints, ramp_v_per_s)


def cycle_windows(profile: Profile, window_s: float = CYCLE_WINDOW_S) -> list[tuple[float, float]]:
    """The last ``window_s`` of every step of a profile (for the judge)."""
    assert profile.duration_s is not None
    starts = [s.t_s for s in profile.setpoints]
    ends = [*starts[1:], profile.duration_s]
    return [(max(a, b - window_s), b - 1e-6) for a, b in zip(starts, ends, strict=True)]


@dataclass(frozen=True)
class SpecWeights:
    """Each ~10 at twice its limit: far above the objective's own terms (~1 each at the
    limit), so a candidate that meets every step beats one that is better elsewhere."""

    overshoot: float = 10.0
    settle: float = 10.0
    unsettled: float = 10.0
    steady: float = 10.0
    cycle: float = 10.0


SEARCH_MARGIN = 0.85
"""The search aims at this share of each overshoot and settling limit: the model it
runs is identified, not the rig, and gains that just meet the limits on the model
miss them on the rig by its error (a ramp fitted a few % slow, the noise)."""


def spec_cost(
    m: dict[str, np.ndarray],
    limits: Sequence[StepLimit],
    w: SpecWeights = SpecWeights(),
    margin: float = SEARCH_MARGIN,
) -> np.ndarray:
    """Penalties per run beyond ``margin`` of each step's overshoot and settling limits
    and beyond its steady and limit-cycle limits: zero where all are met, each term the
    relative excess (an unsettled step costs ``unsettled`` + 1)."""
    cost = np.zeros_like(m["iae_target"])
    ov_limit = margin * OVERSHOOT_PCT
    for i, lim in enumerate(limits):
        ov, ts = m[f"ov{i}_pct"], m[f"ts{i}_s"]
        cost = cost + w.overshoot * np.maximum(0.0, ov - ov_limit) / ov_limit
        settle = margin * lim.settle_limit_s
        over = np.maximum(0.0, ts - settle) / settle
        cost = cost + np.where(np.isfinite(ts), w.settle * over, w.unsettled + 1.0)
        steady, cycle = m.get(f"steady{i}_pct"), m.get(f"cycle{i}_pct")
        if steady is not None:
            cost = cost + w.steady * np.maximum(0.0, steady - STEADY_PCT) / STEADY_PCT
        if cycle is not None:
            cost = cost + w.cycle * np.maximum(0.0, cycle - CYCLE_PCT) / CYCLE_PCT
    return cost


@dataclass(frozen=True)
class SpecRow:
    """One step of a run against its limits."""

    limit: StepLimit
    overshoot_pct: float
    settle_s: float
    steady_pct: float
    cycle_pct: float

    @property
    def met(self) -> bool:
        return (
            self.overshoot_pct <= OVERSHOOT_PCT
            and self.settle_s <= self.limit.settle_limit_s
            and self.steady_pct <= STEADY_PCT
            and self.cycle_pct <= CYCLE_PCT
        )


def spec_rows(
    m: dict[str, np.ndarray], limits: Sequence[StepLimit], index: tuple[int, ...]
) -> list[SpecRow]:
    """The rows of one run (``index`` into the metrics' arrays; unsettled: inf)."""

    def at(key: str) -> float:
        v = float(np.asarray(m[key])[index].mean()) if key in m else float("nan")
        return float("inf") if key.startswith("ts") and not np.isfinite(v) else v

    return [
        SpecRow(lim, at(f"ov{i}_pct"), at(f"ts{i}_s"), at(f"steady{i}_pct"), at(f"cycle{i}_pct"))
        for i, lim in enumerate(limits)
    ]


STEADY_WINDOW_S = 100.0
STEADY_MEAN_S = 5.0


def step_holds(
    result: BatchResult, profile: Profile, cycle_window_s: float = CYCLE_WINDOW_S
) -> dict[str, np.ndarray]:
    """Per setpoint step i, over a batch: ``steady{i}_pct`` the largest |5 s mean of e|
    in its last 100 s and ``cycle{i}_pct`` half the raw level's peak-to-peak over its
    last ``cycle_window_s`` (% of span), as the judge's run-wide figures."""
    from tankctl.batch.judge import moving_mean

    assert profile.duration_s is not None
    t, theta = result.t_s, result["level_v"]
    e = result.target_v[None, :] - theta
    half = round(STEADY_MEAN_S / result.period_s / 2.0)
    starts = [s.t_s for s in profile.setpoints]
    out: dict[str, np.ndarray] = {}
    for i, (a, b) in enumerate(zip(starts, [*starts[1:], profile.duration_s], strict=True)):
        last = (t >= max(a, b - STEADY_WINDOW_S) - 1e-9) & (t < b - 1e-9)
        e_mean = moving_mean(e[:, last], half)
        out[f"steady{i}_pct"] = np.max(np.abs(e_mean), axis=1) * PCT_PER_V
        tail = theta[:, (t >= max(a, b - cycle_window_s) - 1e-9) & (t < b - 1e-9)]
        out[f"cycle{i}_pct"] = (tail.max(axis=1) - tail.min(axis=1)) / 2.0 * PCT_PER_V
    return out


STAIRCASE_POPSIZE = 30
"""CMA-ES population on a staircase: a batch's cost is its cycles, hardly its runs, so
a larger generation costs little more and 8 of them keep ``tune`` within 3 minutes."""
STAIRCASE_BUDGET = 240
STAIRCASE_SIGMA = 0.1
"""CMA-ES's first step on a staircase (normalised log space): twice the step around a
model's (``commissioning.MODEL_SIGMA``), for 8 generations to reach where every
step's limits are met."""


def render_rows(rows: Sequence[SpecRow]) -> list[list[str]]:
    """A header (with the limits) and one line of cells per step."""
    out = [
        ["step %", "T, t_d s", f"ov %≤{OVERSHOOT_PCT:g}", "Ts s", "limit s",
         f"steady %≤{STEADY_PCT:g}", f"cycle %≤{CYCLE_PCT:g}", "met"]
    ]  # fmt: skip
    for r in rows:
        lim = r.limit
        out.append(
            [
                f"{lim.from_pct:.0f}→{lim.to_pct:.0f}",
                f"{lim.tau_s:.0f}, {lim.dead_time_s:.1f}",
                f"{r.overshoot_pct:.1f}",
                "never" if not np.isfinite(r.settle_s) else f"{r.settle_s:.0f}",
                f"{lim.settle_limit_s:.0f}",
                f"{r.steady_pct:.2f}",
                f"{r.cycle_pct:.2f}",
                "yes" if r.met else "NO",
            ]
        )
    return out


def rows_from_run(
    samples: dict[str, np.ndarray],
    limits: Sequence[StepLimit],
    end_s: float,
    *,
    cycle_window_s: float = 200.0,
) -> list[SpecRow]:
    """Each step of a logged run (``tankctl.log.read.read_run(...).samples``) against its
    limits: overshoot and settling as ``tankctl analyze`` gives them, the steady error
    (largest |5 s mean of e| over the step's last 100 s) and the limit cycle (half the
    raw level's peak-to-peak over its last ``cycle_window_s``)."""
    from tankctl.analysis.steps import analyze

    t, level = samples["t_s"], samples["level_pct"]
    metrics = analyze(samples, steps=[(lim.t_s, lim.to_pct) for lim in limits])
    ends = [lim.t_s for lim in limits[1:]] + [end_s]
    half = max(1, round(STEADY_MEAN_S / float(np.median(np.diff(t))) / 2.0))
    rows = []
    for lim, st, b in zip(limits, metrics.steps, ends, strict=True):
        last = (t >= b - STEADY_WINDOW_S) & (t < b)
        e = lim.to_pct - level[last]
        kernel = np.ones(2 * half + 1) / (2 * half + 1)
        steady = float(np.max(np.abs(np.convolve(e, kernel, mode="valid"))))
        tail = level[(t >= b - cycle_window_s) & (t < b)]
        cycle = float(np.ptp(tail) / 2.0)
        settle = st.settling_time_s if st.settling_time_s is not None else float("inf")
        rows.append(SpecRow(lim, st.overshoot_pct, settle, steady, cycle))
    return rows


def print_spec(
    limits: Sequence[StepLimit],
    metrics: dict[str, np.ndarray],
    index: tuple[int, ...],
    plant: str,
    label: str,
) -> list[SpecRow]:
    """Print one run's steps against the specification (a rich table) and a line that
    says at how many steps it is met."""
    from rich.console import Console
    from rich.table import Table

    rows = spec_rows(metrics, limits, index)
    table = Table(title=f"{label} gains on {plant}, per step against the specification")
    header, *body = render_rows(rows)
    for col in header:
        table.add_column(col, justify="right")
    for cells in body:
        table.add_row(*cells)
    console = Console()
    console.print(table)
    met = sum(r.met for r in rows)
    console.print(f"{label}: specification met at {met} of {len(rows)} steps")
    return rows
