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

from tankctl.analysis.identify import Fopdt
from tankctl.batch.metrics import compute, disturbance_starts
from tankctl.batch.sim import simulate_batch
from tankctl.config import FopdtPlant, GainSet, Plant, Profile, RigConfig, TorricelliPlant
from tankctl.core.units import SPAN_V
from tankctl.hal.sim.plants import torricelli_constants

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
                "overshoot_median_pct": median_or_none(ov_known),
                "overshoot_max_pct": max(ov_known, default=None),
                "settling_median_s": median_or_none(ts_known) if len(ts_known) == len(ts) else None,
                "settling_max_s": max(ts_known) if len(ts_known) == len(ts) else None,
                "unsettled": len(ts) - len(ts_known),
            }
        iae = [p.iae_v_s for p in self.plants]
        out["iae_median_v_s"] = median_or_none(iae)
        out["iae_max_v_s"] = max(iae)
        out["tv_median_v_per_s"] = median_or_none([p.tv_v_per_s for p in self.plants])
        return out


def median_or_none(xs: Sequence[float]) -> float | None:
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
    every = [ctl.gains(p) for p in plants]
    fixed = all(g is every[0] for g in every)
    size = len(plants) if fixed else chunk  # one gain set: every plant in one batch
    for start in range(0, len(plants), size):
        group = list(plants[start : start + size])
        gain_sets = every[start : start + size]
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


# --- the study: controllers, run, tables ------------------------------------------------------


def pi_gain_set(name: str, description: str, pid: Any) -> GainSet:
    return GainSet(name=name, description=description, pid=pid)


def _fixed(gains: GainSet) -> Callable[[GridPlant], GainSet]:
    return lambda _p: gains


def _per_plant_pi(label: str, make: Callable[[Fopdt], Any]) -> Callable[[GridPlant], GainSet]:
    cache: dict[str, GainSet] = {}

    def gains(p: GridPlant) -> GainSet:
        if p.key not in cache:
            cache[p.key] = pi_gain_set(label, f"from {p.key}", make(p.model))
        return cache[p.key]

    return gains


def controllers(
    default: GainSet,
    *,
    laws: Sequence[str] = ("ntsmc",),
    model: Fopdt = NOMINAL,
    per_plant: bool = False,
) -> list[Controller]:
    """The default set's laws and the SIMC and λ-PI references, fixed (from ``model``)
    or computed from each plant's own model (``per_plant``: the formula path)."""
    from tankctl.analysis.model_gains import from_model, lambda_pi, simc_pi

    out: list[Controller] = []
    cache: dict[str, GainSet] = {}

    def formula(p: GridPlant) -> GainSet:
        if p.key not in cache:
            cache[p.key] = from_model(default, p.model, name=p.key, source=p.key)
        return cache[p.key]

    for law in laws:
        if getattr(default, law) is None:
            continue
        name = "SMCr" if law == "smcr" else law.upper()
        if not per_plant:
            label = f"{name} {default.name}"
        elif law in ("ntsmc", "tsmc", "smc"):
            label = f"{name} {default.name} scaled to the plant"
        else:  # the formula path's own: SMCr's published tuning, the λ-PI
            label = f"{name} from the plant's model"
        out.append(Controller(label, law, formula if per_plant else _fixed(default)))
    for label, make in (("SIMC PI", simc_pi), ("λ-PI (λ = 3θ)", lambda_pi)):
        if per_plant:
            out.append(Controller(f"{label} per plant", "pid", _per_plant_pi(label, make)))
        else:
            fixed = pi_gain_set(label, f"from K {model.gain:g}, T {model.tau_s:g} s, "
                                f"L {model.dead_time_s:g} s", make(model))  # fmt: skip
            out.append(Controller(label, "pid", _fixed(fixed)))
    return out


@dataclass
class Study:
    summaries: list[LawSummary]
    setup: dict[str, Any]
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "setup": self.setup,
            "seconds": self.seconds,
            "controllers": [
                {**s.summary(), "per_plant": [vars(p) for p in s.plants]} for s in self.summaries
            ],
        }


def run_study(
    default: GainSet,
    *,
    rig: RigConfig,
    profile: Profile,
    laws: Sequence[str] = ("ntsmc",),
    model: Fopdt = NOMINAL,
    per_plant: bool = False,
    seed: int = 1,
    plants: Sequence[GridPlant] | None = None,
    progress: Callable[[str], None] | None = None,
) -> Study:
    import time

    start = time.perf_counter()
    grid_plants = list(plants) if plants is not None else grid()
    summaries = []
    for ctl in controllers(default, laws=laws, model=model, per_plant=per_plant):
        if progress:
            progress(ctl.label)
        summaries.append(run_controller(ctl, grid_plants, rig=rig, profile=profile, seed=seed))
    setup = {
        "plants": len(grid_plants),
        "profile": profile.name,
        "rig": rig.name,
        "seed": seed,
        "default_gains": default.name,
        "reference_model": None
        if per_plant
        else {"gain": model.gain, "tau_s": model.tau_s, "dead_time_s": model.dead_time_s},
        "per_plant": per_plant,
        "limit_cycle_pct": LIMIT_CYCLE_PCT,
    }
    return Study(summaries, setup, time.perf_counter() - start)


def cell(x: float | None, digits: int = 1) -> str:
    return "—" if x is None else f"{x:.{digits}f}"


COLUMNS = (
    "controller",
    "limit cycles",
    "worst ±%",
    "Ov step 1 med / max %",
    "Ov step 2 med / max %",
    "Ts step 1 med / max s",
    "Ts step 2 med / max s",
    "IAE med / max V·s",
    "TV med V/s",
)


def table_rows(study: Study) -> list[list[str]]:
    rows = []
    for s in study.summaries:
        d = s.summary()
        cells = [d["controller"], f"{d['limit_cycles']} / {d['plants']}",
                 cell(d["worst_limit_cycle_pct"], 2)]  # fmt: skip
        for n in (1, 2):
            st = d.get(f"step{n}")
            cells.append("—" if st is None else f"{cell(st['overshoot_median_pct'])} / "
                         f"{cell(st['overshoot_max_pct'])} ({st['judged']})")  # fmt: skip
        for n in (1, 2):
            st = d.get(f"step{n}")
            if st is None:
                cells.append("—")
            elif st["unsettled"]:
                cells.append(f"{st['unsettled']} not settled")
            else:
                cells.append(f"{cell(st['settling_median_s'], 0)} / "
                             f"{cell(st['settling_max_s'], 0)}")  # fmt: skip
        cells.append(f"{cell(d['iae_median_v_s'])} / {cell(d['iae_max_v_s'])}")
        cells.append(cell(d["tv_median_v_per_s"], 3))
        rows.append(cells)
    return rows


NOTES = (
    "44 plants: FOPDT K {0.45, 0.64, 0.85} × T {25, 35, 50} s × dead time {2, 4, 6, 8} s and "
    "8 √h tanks calibrated by the 3.5 V step; paper protocol (0→40 % at 0 s, 40→50 % at "
    "600 s, +1.2 % level for 10 s at 800 s, 1000 s), 100 ms, 2 mV noise, 12-bit AI, batch "
    "simulator. Limit cycle: half peak-to-peak of the level over the 200 s before the "
    "second step or the last 100 s, above 0.5 % of span. Ov in % of the step, (n) plants "
    "judged: where K·5 V cannot reach 50 % only the first step counts. Ts into ±2 % of the "
    "step. IAE against the target over the run, every plant. The PI references run on "
    "tankctl's PID law (anti-windup by conditional integration)."
)


def markdown_table(study: Study) -> str:
    """The table alone, as docs/commissioning.md quotes it (its prose has the notes)."""
    lines = ["| " + " | ".join(COLUMNS) + " |", "|---|" + "---:|" * (len(COLUMNS) - 1)]
    lines += ["| " + " | ".join(r) + " |" for r in table_rows(study)]
    return "\n".join(lines) + "\n"


def markdown(study: Study) -> str:
    return markdown_table(study) + "\n" + NOTES + "\n"


def docs_command(*, per_plant: bool, laws: Sequence[str]) -> str:
    """The command line that names a block of DOC: the study's defaults but these two."""
    words = ["tankctl study robustness"]
    if per_plant:
        words.append("--per-plant")
    if list(laws) != ["ntsmc"]:
        words.append("--laws " + ",".join(laws))
    return " ".join([*words, "--write-docs"])
