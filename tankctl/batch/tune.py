"""Gain search on the batch simulator: CMA-ES (the ``cma`` package) in log space.

Each candidate gain set is simulated on every plant × noise seed of the study
in one batch, on the profile's setpoint path (its ramp or filter, else the gain
set's own filter); its cost is the weighted mean over plants (mean over seeds)
of what an engineer judges a run by (``tankctl.batch.judge``, docs/control.md):

    IAE_target/iae_ref                              error against the target, V·s
  + w_overshoot · Σ_steps overshoot/overshoot_ref   % of the step
  + w_settle    · Σ_steps settling/settle_ref       ±2 % of the step (unsettled: the
                                                     whole window + settle_ref)
  + w_load      · Σ_loads recovery/load_ref         back within ±0.2 % of span
                                                     (never: the whole window + load_ref)
  + w_tv        · TV/tv_ref                         total variation of u, V/s
  + w_steady    · max(0, steady − steady_limit)/steady_limit     5 s mean |e|, %
  + w_cycle     · max(0, cycle − cycle_limit)/cycle_limit        half p-p, last 200 s, %
  + w_clamp     · (time at a clamp)/duration
  + w_fault     · (tripped or signal outside NE43)

with the references chosen so that each term is ~1 at the specification's limit
(overshoot 5 %, settling 60 s, recovery 60 s, TV 0.1 V/s) and IAE at its floor
(43 V·s, what any 0–5 V input can reach on Eq 29).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tankctl.batch.judge import judge
from tankctl.batch.metrics import compute, disturbance_starts
from tankctl.batch.sim import simulate_batch
from tankctl.batch.stairs import StepLimit, cycle_windows, spec_cost, step_holds
from tankctl.config import ActuatorSim, GainSet, Plant, Profile, RigConfig

# Search space per law: parameter -> (low, high), searched in log10.
SPACES: dict[str, dict[str, tuple[float, float]]] = {
    "ntsmc": {
        "h1": (1e-7, 10.0),
        "h2": (1e-4, 10.0),
        "h3": (1e-5, 10.0),
        "h4": (1e-5, 10.0),
        "k": (1e-4, 5.0),
        "omega": (1e-3, 10.0),
        "setpoint_weight": (0.05, 2.0),
        "tracking_s": (0.1, 300.0),
        "model_weight_a": (1e-3, 1.0),
        "model_weight_b": (1e-3, 1.0),
        "feedforward_weight": (1e-3, 1.0),
    },
    "tsmc": {"beta": (1e-3, 2.0), "w": (1e-4, 5.0), "omega": (1e-3, 10.0), "eps": (1e-4, 1.0)},
    "smc": {"gamma": (1e-3, 2.0), "rho": (1e-4, 5.0), "phi": (1e-3, 10.0)},
    "pid": {"kp": (1e-2, 100.0), "ki": (1e-4, 10.0), "kd": (1e-4, 100.0)},
    "smcr": {
        "lambda1": (1e-3, 10.0),
        "lambda0": (1e-5, 1.0),
        "kd": (1e-2, 100.0),
        "delta": (1e-2, 100.0),
    },
}
DERIVATIVE_TAU_S = (0.1, 30.0)
"""Searched for every law (its own derivative_tau_s): the derivative filter sets how
much sensor noise reaches u."""


REFERENCE_SPACE: dict[str, tuple[float, float]] = {
    "reference_lag_s": (0.1, 60.0),
    "reference_headroom_v": (1e-3, 3.0),
    "reference_weight": (0.05, 1.0),
    "level_tau_s": (0.05, 10.0),
}
"""With a reference model in the base set (NTSMC): its K, T, L are the model's and
stay; its speed, the output left to feedback, the share fed forward and the level
filter are searched. The setpoint weight and the r-feedforward then duplicate the
reference and are not searched."""
REDUNDANT_WITH_REFERENCE = ("setpoint_weight", "feedforward_weight")


def staircase_space(law: str, base: GainSet) -> dict[str, tuple[float, float]]:
    """On a staircase through a nonlinear tank's operating points, the reference model's
    time constant (within half to twice the middle point's T) and its schedule's slope
    range are searched too: one FOPDT cannot be right at every point, and which
    compromise settles every step in time is what the staircase judges."""
    section = getattr(base, law, None)
    tau = float(getattr(section, "reference_tau_s", 0.0))
    if getattr(section, "reference_gain", 0.0) <= 0.0 or tau <= 0.0:
        return {}
    return {"reference_tau_s": (0.5 * tau, 2.0 * tau), "reference_gain_range": (1.05, 3.0)}


def space_for(law: str, base: GainSet | None = None) -> dict[str, tuple[float, float]]:
    """The searched parameters of ``law`` and their bounds (``base``: the start set)."""
    space = {**SPACES[law], "derivative_tau_s": DERIVATIVE_TAU_S}
    section = None if base is None else getattr(base, law, None)
    if getattr(section, "reference_gain", 0.0) > 0.0:
        for name in REDUNDANT_WITH_REFERENCE:
            space.pop(name)
        space.update(REFERENCE_SPACE)
    return space


@dataclass(frozen=True)
class Weights:
    iae_ref: float = 43.0
    overshoot: float = 1.0
    overshoot_ref_pct: float = 5.0
    settle: float = 0.5
    settle_ref_s: float = 60.0
    load: float = 0.5
    load_ref_s: float = 60.0
    tv: float = 0.3
    tv_ref: float = 0.1
    steady: float = 2.0
    steady_limit_pct: float = 0.3
    cycle: float = 5.0
    cycle_limit_pct: float = 0.3
    clamp: float = 0.0
    fault: float = 10.0


@dataclass
class Study:
    law: str
    base: GainSet
    plants: Sequence[tuple[str, Plant]]
    seeds: Sequence[int]
    rig: RigConfig
    profile: Profile
    period_s: float = 0.1
    weights: Weights = field(default_factory=Weights)
    plant_weights: Sequence[float] | None = None
    """Weight of each plant in the mean (default equal)."""
    actuators: Sequence[ActuatorSim | None] | None = None
    """One pump drive per plant (None in it: the ideal drive); None: the rig's."""
    spec: Sequence[StepLimit] | None = None
    """Per-step limits of the profile's steps (``tankctl.batch.stairs``), judged as
    penalties on the plants of ``spec_plants``; None: the objective alone."""
    spec_plants: Sequence[int] = ()
    extra_space: dict[str, tuple[float, float]] = field(default_factory=dict)
    """Parameters searched beside the law's space (``staircase_space``)."""

    def space(self) -> dict[str, tuple[float, float]]:
        return {**space_for(self.law, self.base), **self.extra_space}

    def gain_set(self, values: dict[str, float]) -> GainSet:
        section = self.base.for_law(self.law)
        return dataclasses.replace(self.base, **{self.law: dataclasses.replace(section, **values)})

    def evaluate(self, candidates: Sequence[GainSet]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """(cost per candidate, metrics shaped (plants, candidates, seeds))."""
        res = simulate_batch(
            self.law,
            list(candidates),
            [p for _, p in self.plants],
            list(self.seeds),
            rig=self.rig,
            profile=self.profile,
            period_s=self.period_s,
            actuators=None
            if self.actuators is None
            else [a if a is not None else ActuatorSim() for a in self.actuators],
        )
        m = compute(res, disturbance_starts_s=disturbance_starts(self.profile))
        m.update(
            judge(
                res,
                load_starts_s=[d.t_s for d in self.profile.loads],
                offset_starts_s=[d.t_s for d in self.profile.disturbances],
                cycle_windows_s=None if self.spec is None else cycle_windows(self.profile),
            )
        )
        cost = run_cost(m, self.weights, (res.t_s.size - 1) * self.period_s)
        shape = res.shape
        w = np.ones(shape[0]) if self.plant_weights is None else np.asarray(self.plant_weights)
        if self.spec is not None:
            m.update(step_holds(res, self.profile))
            judged = np.isin(res.plant_index, list(self.spec_plants))
            # At full strength in the weighted mean: the limits are the rig's own.
            full = w.sum() / w[list(self.spec_plants)].sum()
            cost = cost + np.where(judged, full * spec_cost(m, self.spec), 0.0)
        per_plant = cost.reshape(shape).mean(axis=2)  # (plants, candidates)
        per_candidate = (w[:, None] * per_plant).sum(axis=0) / w.sum()
        return per_candidate, {k: v.reshape(shape) for k, v in m.items()}


def run_cost(m: dict[str, np.ndarray], w: Weights, duration_s: float) -> np.ndarray:
    """The objective of the module doc, per run (1e6 where it is not finite)."""
    cost = m["iae_target"] / w.iae_ref + w.tv * m["tv_per_s"] / w.tv_ref
    for key in sorted(k for k in m if k.startswith("ov") and k[2:-4].isdigit()):
        cost = cost + w.overshoot * m[key] / w.overshoot_ref_pct
    for key in sorted(k for k in m if k.startswith("ts") and k[2:-2].isdigit()):
        ts = np.where(np.isfinite(m[key]), m[key], duration_s + w.settle_ref_s)
        cost = cost + w.settle * ts / w.settle_ref_s
    for key in sorted(k for k in m if k.startswith("rec") and k[3:-2].isdigit()):
        rec = np.where(np.isfinite(m[key]), m[key], duration_s + w.load_ref_s)
        cost = cost + w.load * rec / w.load_ref_s
    steady = np.maximum(0.0, m["steady_pct"] - w.steady_limit_pct) / w.steady_limit_pct
    cycle = np.maximum(0.0, m["cycle_pct"] - w.cycle_limit_pct) / w.cycle_limit_pct
    cost = (
        cost
        + w.steady * steady
        + w.cycle * cycle
        + w.clamp * m["clamp_s"] / duration_s
        + w.fault * np.maximum(m["tripped"], m["unmodelled"])
    )
    return np.where(np.isfinite(cost), cost, 1e6)


@dataclass
class TuneResult:
    values: dict[str, float]
    cost: float
    evaluations: int
    generations: int
    start_cost: float
    stop: str


def start_values(study: Study) -> dict[str, float]:
    """The base gain set's values of the searched parameters (SMCr: its resolved tuning)."""
    section = study.base.for_law(study.law)
    if study.law == "smcr":
        from tankctl.laws.smcr import SmcrTuning

        t = SmcrTuning(section)
        law = {"lambda1": t.lambda1, "lambda0": t.lambda0, "kd": t.kd, "delta": t.delta}
    else:
        space = study.space()
        law = {name: float(getattr(section, name)) for name in space if name != "derivative_tau_s"}
    return {**law, "derivative_tau_s": study.base.derivative_tau_for(study.law)}


def _encode(values: dict[str, float], space: dict[str, tuple[float, float]]) -> list[float]:
    out = []
    for name, (lo, hi) in space.items():
        v = min(max(values[name], lo), hi)  # 0 (e.g. kd 0) starts at the low bound
        out.append((math.log10(v) - math.log10(lo)) / (math.log10(hi) - math.log10(lo)))
    return out


def _decode(x: Sequence[float], space: dict[str, tuple[float, float]]) -> dict[str, float]:
    out = {}
    for xi, (name, (lo, hi)) in zip(x, space.items(), strict=True):
        frac = min(max(float(xi), 0.0), 1.0)
        out[name] = float(10 ** (math.log10(lo) + frac * (math.log10(hi) - math.log10(lo))))
    return out


SIGMA0 = 0.15
"""CMA-ES's first step, in the normalised log space of each parameter's bounds."""


def tune(
    study: Study,
    *,
    budget: int,
    seed: int,
    popsize: int | None = None,
    sigma0: float = SIGMA0,
    progress: Callable[[int, float], None] | None = None,
) -> TuneResult:
    """CMA-ES over the law's space from the base gain set; ``budget`` candidate evaluations."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # cma warns that matplotlib is missing (plots only)
        import cma

    space = study.space()
    start = start_values(study)
    x0 = _encode(start, space)
    opts: dict[str, Any] = {
        "bounds": [0.0, 1.0],
        "seed": seed,
        "maxfevals": budget,
        "verbose": -9,
    }
    if popsize is not None:
        opts["popsize"] = popsize
    es = cma.CMAEvolutionStrategy(x0, sigma0, opts)
    start_cost = float(study.evaluate([study.gain_set(start)])[0][0])
    # Until a candidate beats it, the best is the start itself (not its encoding: a value
    # outside the bounds, e.g. tracking_s 0 = the freeze rule, is clipped there).
    best_x: list[float] | None = None
    best_f = start_cost
    evaluations = generations = 0
    if progress:
        progress(0, best_f)
    while not es.stop() and evaluations < budget:
        xs = es.ask()
        xs = xs[: max(1, budget - evaluations)] if len(xs) > budget - evaluations else xs
        costs, _ = study.evaluate([study.gain_set(_decode(x, space)) for x in xs])
        if len(xs) == es.popsize:
            es.tell(xs, costs.tolist())
        evaluations += len(xs)
        generations += 1
        i = int(np.argmin(costs))
        if costs[i] < best_f:
            best_f, best_x = float(costs[i]), list(xs[i])
        if progress:
            progress(evaluations, best_f)
    stop = ", ".join(f"{k}" for k in es.stop()) or "budget"
    values = dict(start) if best_x is None else _decode(best_x, space)
    return TuneResult(values, best_f, evaluations, generations, start_cost, stop)
