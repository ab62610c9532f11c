"""Identification from a staircase of open-loop output steps (``identify --run``).

Each step is one operating point: an FOPDT is fitted to its segment with the
single-step fits (``tankctl.analysis.identify.fit_all``, least squares). Over the
whole staircase one FOPDT and one √h tank with a dead zone are fitted
(``tankctl.analysis.tankfit``); the model with the lower RMS of simulated vs measured
level is chosen, the √h tank (the one a linear tank is not) only if its RMS is
below ``PARSIMONY`` times the FOPDT's. Both have a pump dead zone.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from tankctl.analysis import tankfit
from tankctl.analysis.identify import Fopdt, fit_all

PARSIMONY = 0.8
"""The √h tank is chosen only if its RMS is below this share of the FOPDT's."""

FOPDT = "fopdt"
SQRT = "sqrt-dead-zone"


@dataclass(frozen=True)
class PointFit:
    """One operating point: the step and the FOPDT fitted to its segment."""

    u0_v: float
    u1_v: float
    y0_v: float
    y1_v: float
    """The level at the end of the segment (mean of its last 10 s)."""
    model: Fopdt
    rms_v: float
    t_step_s: float = float("nan")
    """The step's time on the clock of ``StaircaseFit.trace`` (for a plot)."""
    t_end_s: float = float("nan")


@dataclass(frozen=True)
class StaircaseFit:
    points: list[PointFit]
    fopdt: Fopdt
    fopdt_rms_v: float
    tank: tankfit.SqrtTank
    tank_rms_v: float
    chosen: str
    trace: tankfit.Trace
    """The staircase the whole-staircase models were fitted to (for a plot)."""
    fopdt_dead_zone_v: float = 0.0
    """The whole-staircase FOPDT's dead zone (``fopdt``'s K is the dead-zoned output's)."""
    full_scale_v: float = 5.0
    fopdt_ramp: tuple[float, float] | None = None
    """Where the staircase shows a VFD ramp: the whole-staircase FOPDT's (L, ramp s/V)
    with the ramp apart (``fopdt``'s L holds its delay; the √h tank's ramp is
    ``tank.ramp_s_per_v``, its L then without it)."""

    @property
    def chosen_rms_v(self) -> float:
        return self.tank_rms_v if self.chosen == SQRT else self.fopdt_rms_v

    @property
    def fopdt_dead_ramp(self) -> tuple[float, float]:
        """The whole-staircase FOPDT's (L, ramp s/V) as simulated: the ramp apart where
        one was seen, else (its L, 0)."""
        return (self.fopdt.dead_time_s, 0.0) if self.fopdt_ramp is None else self.fopdt_ramp

    @property
    def ramp_v_per_s(self) -> float:
        """The chosen model's VFD ramp (V/s), 0 where none is visible."""
        if self.chosen == SQRT:
            return tankfit.ramp_v_per_s(self.tank.ramp_s_per_v)
        return tankfit.ramp_v_per_s(self.fopdt_dead_ramp[1])

    @property
    def ramp_dead_time_s(self) -> float:
        """The chosen model's dead time with the ramp apart (its L without a ramp)."""
        return self.tank.dead_time_s if self.chosen == SQRT else self.fopdt_dead_ramp[0]


def fit_staircase(
    samples: dict[str, np.ndarray], output_steps: Sequence[Any], full_scale_v: float = 5.0
) -> StaircaseFit:
    """The per-point table and both whole-staircase fits (ValueError: nothing to fit).

    ``output_steps`` are the log's MANUAL output steps in order
    (``tankctl.runtime.steptest.output_steps``); ``full_scale_v`` the dead zone's."""
    steps = [s for s in output_steps if s.t_end_s - s.t_step_s >= 10.0]
    if len(steps) < 2:
        raise ValueError(f"{len(steps)} output step(s) of 10 s or more: a staircase needs 2")
    t, u, y = samples["t_s"], samples["u_v"], samples["level_v"]
    inside = (t >= steps[0].t_step_s - 5.0) & (t <= steps[-1].t_end_s)
    t0 = float(t[inside][0])  # the trace's clock starts here
    points = []
    for s in steps:
        ls = fit_all(s.t_s, s.level_v, s.du_v, t_step_s=s.t_step_s, y0=s.y0_v)[1]
        tail = s.level_v[s.t_s >= s.t_end_s - 10.0]
        y1 = float(np.nanmean(tail))
        points.append(
            PointFit(
                s.u0_v, s.u1_v, s.y0_v, y1, ls.model, ls.rms_v, s.t_step_s - t0, s.t_end_s - t0
            )
        )
    trace = tankfit.resample(t[inside], u[inside], y[inside])
    first = points[len(points) // 2].model
    steady = [(p.u1_v, p.y1_v) for p in points if p.y1_v > 0.0]
    dz0 = tankfit.fopdt_start_dead_zone(steady, full_scale_v)
    dead = float(np.median([p.model.dead_time_s for p in points]))
    longest = max(p.model.dead_time_s for p in points)
    k0 = first.gain * (full_scale_v - dz0) / full_scale_v  # the dead-zoned output's gain
    folded, apart = tankfit.fit_fopdt(trace, (k0, first.tau_s, dead, dz0), full_scale_v, longest)
    k, tau, dead_f, dz, _ = folded
    fopdt = Fopdt(k, tau, dead_f)
    best = folded if apart is None else apart
    simulated = tankfit.simulate_fopdt(trace, *best[:4], full_scale_v, best[4])
    fopdt_rms = tankfit.rms_v(trace, simulated)
    fopdt_ramp = None if apart is None else (apart[2], apart[4])
    start = tankfit.sqrt_start(
        steady,
        [(0.5 * (p.y0_v + p.y1_v), p.model.tau_s) for p in points if p.y0_v > 0.0],
        dead,
        full_scale_v,
    )
    tank = tankfit.fit_sqrt(trace, start, longest)
    tank_rms = tankfit.rms_v(trace, tankfit.simulate_sqrt(trace, tank))
    chosen = SQRT if tank_rms < PARSIMONY * fopdt_rms else FOPDT
    return StaircaseFit(
        points, fopdt, fopdt_rms, tank, tank_rms, chosen, trace, dz, full_scale_v, fopdt_ramp
    )
