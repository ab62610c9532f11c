"""The robustness study: fixed gains over a grid of 44 plants, paper protocol.

The grid (issue 12): FOPDT K ∈ {0.45, 0.64, 0.85} × T ∈ {25, 35, 50} s × dead time
∈ {2, 4, 6, 8} s (36 plants) and 8 √h tanks calibrated, as the nominal one is
(``hal.plants.torricelli_constants``: a 3.5 V step from empty fitted with Eq 28
gives back K, T, t_d), to K/T/t_d = 0.64/35/4, 0.45/35/4, 0.85/35/4, 0.64/25/4,
0.64/50/4, 0.64/35/2, 0.64/35/6, 0.64/35/8.

Controllers: the default NTSMC (the run config's default gain set, as
``tankctl run --controller ntsmc`` uses it), and the reference PI rows computed
by tankctl from the nominal model (SIMC and λ-tuning, ``model_gains``), each one
gain set on every plant (a fixed design facing plant uncertainty). With
``per_plant`` every controller is instead computed from each plant's own model
(``tune --from-model``: the commissioning path).

Per plant and controller, on the batch simulator (the scalar runtime's lock-step
cycle, tested to 1e-9): overshoot (% of the step) and settling (±2 % of the step)
per step, IAE against the target, TV of u, and the limit-cycle amplitude: half
peak-to-peak of the measured level over the last 200 s before the 40 → 50 % step
and over the last 100 s of the run (after the disturbance), the larger; above
0.5 % of span it is a limit cycle. Where K·5 V cannot reach the second setpoint
only the first step is judged (its window and overshoot).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tankctl.batch.metrics import compute, disturbance_starts
from tankctl.batch.sim import simulate_batch
from tankctl.config import FopdtPlant, GainSet, Plant, Profile, RigConfig, TorricelliPlant
from tankctl.hal.plants import torricelli_constants
from tankctl.identify import Fopdt
from tankctl.units import SPAN_V

LIMIT_CYCLE_PCT = 0.5
"""Half peak-to-peak of the level above this (% of span) is a limit cycle."""
BEFORE_STEP_S = 200.0
END_S = 100.0

GRID_K = (0.45, 0.64, 0.85)
GRID_T = (25.0, 35.0, 50.0)
GRID_L = (2.0, 4.0, 6.0, 8.0)
SQRT_H = (
    (0.64, 35.0, 4.0),
    (0.45, 35.0, 4.0),
    (0.85, 35.0, 4.0),
    (0.64, 25.0, 4.0),
    (0.64, 50.0, 4.0),
    (0.64, 35.0, 2.0),
    (0.64, 35.0, 6.0),
    (0.64, 35.0, 8.0),
)
NOMINAL = Fopdt(0.64, 35.0, 4.0)


@dataclass(frozen=True)
class GridPlant:
    key: str
    plant: Plant
    model: Fopdt
    """The FOPDT a step test would identify (the √h tank's calibration values)."""


def grid() -> list[GridPlant]:
    out = [
        GridPlant(f"fopdt K{k:g} T{t:g} L{d:g}", FopdtPlant(gain=k, tau_s=t, dead_time_s=d),
                  Fopdt(k, t, d))
        for k in GRID_K for t in GRID_T for d in GRID_L
    ]  # fmt: skip
    out += [
        GridPlant(
            f"sqrt-h K{k:g} T{t:g} L{d:g}",
            TorricelliPlant(identified_gain=k, identified_tau_s=t, identified_dead_time_s=d),
            Fopdt(k, t, d),
        )
        for k, t, d in SQRT_H
    ]
    return out


def reach_v(plant: Plant, u_v: float) -> float:
    """Steady level (volts of span) the plant settles at with the pump held at ``u_v``."""
    if isinstance(plant, FopdtPlant):
        return min(plant.gain * u_v, SPAN_V)
    if isinstance(plant, TorricelliPlant):
        _, k_pump, k_valve, _ = torricelli_constants(plant)
        return min((k_pump * u_v / k_valve) ** 2, SPAN_V)
    return SPAN_V  # second-order law models: not on the grid


@dataclass
class Controller:
    label: str
    law: str
    gains: Callable[[GridPlant], GainSet]
    """The gain set the controller runs on a plant (the same one for a fixed design)."""


@dataclass
class PlantResult:
    plant: str
    steps_judged: int
    limit_cycle_pct: float
    overshoot_pct: list[float | None]
    settling_s: list[float | None]
    iae_v_s: float
    tv_v_per_s: float
    tripped: bool

    @property
    def limit_cycle(self) -> bool:
        return not (self.limit_cycle_pct <= LIMIT_CYCLE_PCT)


@dataclass
class LawSummary:
    label: str
    law: str
    plants: list[PlantResult] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "controller": self.label,
            "law": self.law,
            "plants": len(self.plants),
            "limit_cycles": sum(p.limit_cycle for p in self.plants),
            "worst_limit_cycle_pct": max(p.limit_cycle_pct for p in self.plants),
            "tripped": sum(p.tripped for p in self.plants),
        }
        steps = max(p.steps_judged for p in self.plants)
        for n in range(steps):
            ov = [p.overshoot_pct[n] for p in self.plants if p.steps_judged > n]
            ts = [p.settling_s[n] for p in self.plants if p.steps_judged > n]
            ov_known = [x for x in ov if x is not None]
            ts_known = [x for x in ts if x is not None]
            out[f"step{n + 1}"] = {
                "judged": len(ov),
                "overshoot_median_pct": _median(ov_known),
                "overshoot_max_pct": max(ov_known, default=None),
                "settling_median_s": _median(ts_known) if len(ts_known) == len(ts) else None,
                "settling_max_s": max(ts_known) if len(ts_known) == len(ts) else None,
                "unsettled": len(ts) - len(ts_known),
            }
        iae = [p.iae_v_s for p in self.plants]
        out["iae_median_v_s"] = _median(iae)
        out["iae_max_v_s"] = max(iae)
        out["tv_median_v_per_s"] = _median([p.tv_v_per_s for p in self.plants])
        return out


def _median(xs: Sequence[float]) -> float | None:
    return float(statistics.median(xs)) if xs else None


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _half_pp_pct(level_v: np.ndarray) -> np.ndarray:
    out: np.ndarray = (level_v.max(axis=1) - level_v.min(axis=1)) / 2.0 * (100.0 / SPAN_V)
    return out


def run_controller(
    ctl: Controller,
    plants: Sequence[GridPlant],
    *,
    rig: RigConfig,
    profile: Profile,
    seed: int = 1,
    chunk: int = 11,
) -> LawSummary:
    """Every plant with the controller's gain set for it (the batch's plants × gain
    sets product, in chunks, keeping the diagonal when the gains differ per plant)."""
    result = LawSummary(ctl.label, ctl.law)
    setpoints = sorted((s.t_s, s.pct) for s in profile.setpoints)
    second = setpoints[1] if len(setpoints) > 1 else None
    u_max = rig.output.u_max_v
    for start in range(0, len(plants), chunk):
        group = list(plants[start : start + chunk])
        gain_sets = [ctl.gains(p) for p in group]
        fixed = all(g is gain_sets[0] for g in gain_sets)
        res = simulate_batch(
            ctl.law,
            gain_sets[:1] if fixed else gain_sets,
            [p.plant for p in group],
            [seed],
            rig=rig,
            profile=profile,
        )
        m = compute(res, disturbance_starts_s=disturbance_starts(profile))
        n_g = 1 if fixed else len(group)
        rows = [i * n_g + (0 if fixed else i) for i in range(len(group))]
        t = res.t_s
        level = res["level_v"]
        end_mask = t > t[-1] - END_S + 1e-9
        if second is not None:
            pre = (t >= second[0] - BEFORE_STEP_S - 1e-9) & (t < second[0] - 1e-9)
        else:
            pre = t > t[-1] - BEFORE_STEP_S + 1e-9
        amp_pre = _half_pp_pct(level[:, pre])
        amp_end = _half_pp_pct(level[:, end_mask])
        for i, p in enumerate(group):
            j = rows[i]
            both = second is None or reach_v(p.plant, u_max) >= second[1] * SPAN_V / 100.0
            judged = min(len(setpoints), 2) if both else 1
            ov = [_finite(float(m[f"ov{n}_pct"][j])) for n in range(judged)]
            ts = [_finite(float(m[f"ts{n}_s"][j])) for n in range(judged)]
            amp = float(amp_pre[j]) if not both else max(float(amp_pre[j]), float(amp_end[j]))
            result.plants.append(
                PlantResult(
                    plant=p.key,
                    steps_judged=judged,
                    limit_cycle_pct=amp,
                    overshoot_pct=ov,
                    settling_s=ts,
                    iae_v_s=float(m["iae"][j]),
                    tv_v_per_s=float(m["tv_per_s"][j]),
                    tripped=bool(m["tripped"][j] > 0.0 or m["unmodelled"][j] > 0.0),
                )
            )
    return result
