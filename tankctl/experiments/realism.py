"""The realism study (issue 21): one gain set on the tank as it really is, not as Eq 29.

The grid: √h and FOPDT tanks both identified as Eq 29 (K 0.64, T 35 s, L 4 s) × pump
dead zone {0, 0.5, 1.0 V} × VFD ramp {none, 0.5, 0.25 V/s} × sensor noise {2, 5 mV}
(36 plants); staircase 0 → 25 → 35 → 55 → 70 % (400 s each), batch simulator, 100 ms.
``quick`` keeps 4 of them (both tanks, no drive and the 1 V dead zone with the 0.25 V/s
ramp, 2 mV): a fast check of the same judging.

Controllers as ``study robustness`` builds them (``robustness.controllers``): the
default set's laws and the SIMC and λ-PI references, fixed from one model or computed
from each plant's own (``per_plant``).

Per plant: overshoot of each step (% of the step, level smoothed over 1 s), settling
into ±2 % of the step, the half peak-to-peak of the raw level over the last 200 s of
each step (limit cycle, above 0.5 % of span), and the largest |5 s mean of e| in the
last 100 s of each reachable step (steady), as ``batch.judge`` computes them. A step
whose target needs more than the pump's 5 V on that plant is unreachable and not
judged (70 % on the FOPDT tanks: K·5 V = 64 %).
"""

from __future__ import annotations

import dataclasses
import itertools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tankctl.analysis.identify import Fopdt
from tankctl.batch.judge import PCT_PER_V, judge, moving_mean
from tankctl.batch.sim import simulate_batch
from tankctl.config import (
    ActuatorSim,
    FopdtPlant,
    GainSet,
    Plant,
    Profile,
    RigConfig,
    SetpointChange,
    SimHardware,
    TorricelliPlant,
)
from tankctl.experiments.robustness import (
    LIMIT_CYCLE_PCT,
    NOMINAL,
    Controller,
    GridPlant,
    cell,
    controllers,
)
from tankctl.hal.sim.actuator import effective_v
from tankctl.hal.sim.plants import torricelli_constants

STEPS_PCT = (25.0, 35.0, 55.0, 70.0)
HOLD_S = 400.0
CYCLE_WINDOW_S = 200.0
STEADY_WINDOW_S = 100.0
STEADY_MEAN_S = 5.0
DEAD_ZONES_V = (0.0, 0.5, 1.0)
RAMPS_V_PER_S = (0.0, 0.5, 0.25)
NOISES_V = (0.002, 0.005)
U_MAX_V = 5.0


@dataclass(frozen=True)
class RealismPlant:
    grid: GridPlant
    """The tank and the FOPDT a step test would identify on it (Eq 29 for every one)."""
    drive: ActuatorSim
    noise_v: float


def grid(*, quick: bool = False) -> list[RealismPlant]:
    """The 36 plants, or the 4 of ``quick``."""
    if quick:
        combos = [(kind, dz, rp, 0.002) for kind in ("fopdt", "sqrt-h") for dz, rp in
                  ((0.0, 0.0), (1.0, 0.25))]  # fmt: skip
    else:
        combos = [
            (kind, dz, rp, nz)
            for nz in NOISES_V
            for kind in ("fopdt", "sqrt-h")
            for dz, rp in itertools.product(DEAD_ZONES_V, RAMPS_V_PER_S)
        ]
    out = []
    for kind, dz, rp, nz in combos:
        plant: Plant = FopdtPlant() if kind == "fopdt" else TorricelliPlant()
        key = f"{kind} dz {dz:g} V ramp {rp:g} V/s noise {nz * 1e3:g} mV"
        drive = ActuatorSim(dead_zone_v=dz, ramp_v_per_s=rp)
        out.append(RealismPlant(GridPlant(key, plant, NOMINAL), drive, nz))
    return out


def staircase() -> Profile:
    return Profile(
        name="staircase",
        duration_s=HOLD_S * len(STEPS_PCT),
        setpoints=tuple(SetpointChange(i * HOLD_S, pct) for i, pct in enumerate(STEPS_PCT)),
    )


def steady_input_v(plant: Plant, drive: ActuatorSim, level_pct: float) -> float:
    """The command that holds ``level_pct`` through the drive (inf: beyond the pump)."""
    h = level_pct / 20.0
    if isinstance(plant, FopdtPlant):
        flow = h / plant.gain
    else:
        assert isinstance(plant, TorricelliPlant)
        _, k_pump, k_valve, _ = torricelli_constants(plant)
        flow = k_valve * h**0.5 / k_pump
    fs, dz = drive.full_scale_v, drive.dead_zone_v
    u = dz + flow * (fs - dz) / fs if dz > 0.0 else flow
    ok = u <= U_MAX_V and effective_v(min(u, U_MAX_V), dz, fs) >= flow - 1e-12
    return u if ok else float("inf")


@dataclass
class RealismResult:
    plant: str
    model: str
    dead_zone_v: float
    ramp_v_per_s: float
    noise_mv: float
    reachable: list[bool]
    overshoot_pct: list[float | None]
    """Per step; None where unreachable."""
    settling_s: list[float | None]
    """Per step; None where unreachable or never settled (see ``reachable``)."""
    limit_cycle_pct: float
    steady_pct: float

    @property
    def limit_cycle(self) -> bool:
        return not (self.limit_cycle_pct <= LIMIT_CYCLE_PCT)


@dataclass
class RealismSummary:
    label: str
    law: str
    plants: list[RealismResult] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "controller": self.label,
            "law": self.law,
            "plants": len(self.plants),
            "limit_cycles": sum(p.limit_cycle for p in self.plants),
            "worst_limit_cycle_pct": max(p.limit_cycle_pct for p in self.plants),
            "worst_steady_pct": max(p.steady_pct for p in self.plants),
        }
        for n, pct in enumerate(STEPS_PCT):
            judged = [p for p in self.plants if p.reachable[n]]
            ov = [x for p in judged if (x := p.overshoot_pct[n]) is not None]
            ts = [x for p in judged if (x := p.settling_s[n]) is not None]
            out[f"step{n + 1}"] = {
                "to_pct": pct,
                "judged": len(judged),
                "overshoot_max_pct": max(ov, default=None),
                "settling_max_s": max(ts, default=None),
                "unsettled": len(judged) - len(ts),
            }
        return out


@dataclass
class RealismStudy:
    summaries: list[RealismSummary]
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


def _with_noise(rig: RigConfig, noise_v: float) -> RigConfig:
    hw = rig.hardware
    assert isinstance(hw, SimHardware)
    sensor = dataclasses.replace(hw.sensor, noise_rms_v=noise_v)
    return dataclasses.replace(rig, hardware=dataclasses.replace(hw, sensor=sensor))


def run_controller(
    ctl: Controller,
    plants: Sequence[RealismPlant],
    *,
    rig: RigConfig,
    seed: int = 1,
    chunk: int = 6,
) -> RealismSummary:
    """Every plant with the controller's gain set for it: one batch per noise level for a
    fixed design, the diagonal of small plants × gain sets products for a per-plant one."""
    out = RealismSummary(ctl.label, ctl.law)
    profile = staircase()
    windows = tuple(((i + 1) * HOLD_S - CYCLE_WINDOW_S, (i + 1) * HOLD_S - 0.1)
                    for i in range(len(STEPS_PCT)))  # fmt: skip
    by_noise: dict[float, list[RealismPlant]] = {}
    for p in plants:
        by_noise.setdefault(p.noise_v, []).append(p)
    for noise_v, same in by_noise.items():
        every = [ctl.gains(p.grid) for p in same]
        fixed = all(g is every[0] for g in every)
        size = len(same) if fixed else chunk
        for start in range(0, len(same), size):
            group = same[start : start + size]
            gain_sets: list[GainSet] = every[start : start + size]
            res = simulate_batch(
                ctl.law,
                gain_sets[:1] if fixed else gain_sets,
                [p.grid.plant for p in group],
                [seed],
                rig=_with_noise(rig, noise_v),
                profile=profile,
                actuators=[p.drive for p in group],
            )
            fig = judge(res, cycle_windows_s=windows)
            # judge's steady figure spans every step; an unreachable one must not count.
            e_v = res.target_v[None, :] - res["level_v"]
            n_g = 1 if fixed else len(group)
            for i, p in enumerate(group):
                j = i * n_g + (0 if fixed else i)
                out.plants.append(_result(p, fig, j, res.t_s, e_v[j]))
    return out


def _result(
    p: RealismPlant, fig: dict[str, np.ndarray], j: int, t_s: np.ndarray, e_v: np.ndarray
) -> RealismResult:
    reach = [bool(np.isfinite(steady_input_v(p.grid.plant, p.drive, pct))) for pct in STEPS_PCT]
    steady = 0.0
    for n, ok in enumerate(reach):
        end_s = (n + 1) * HOLD_S
        last = (t_s >= end_s - STEADY_WINDOW_S - 1e-9) & (t_s < end_s - 1e-9)
        if ok:  # the 5 s mean taken inside the window: the next step's error stays out
            half = round(STEADY_MEAN_S / (t_s[1] - t_s[0]) / 2.0)
            e_mean_v = moving_mean(e_v[None, last], half)
            steady = max(steady, float(np.max(np.abs(e_mean_v))) * PCT_PER_V)
    ov: list[float | None] = []
    ts: list[float | None] = []
    for n, ok in enumerate(reach):
        t = float(fig[f"ts{n}_s"][j])
        ov.append(float(fig[f"ov{n}_pct"][j]) if ok else None)
        ts.append(t if ok and np.isfinite(t) else None)
    return RealismResult(
        plant=p.grid.key,
        model=p.grid.plant.model,
        dead_zone_v=p.drive.dead_zone_v,
        ramp_v_per_s=p.drive.ramp_v_per_s,
        noise_mv=p.noise_v * 1e3,
        reachable=reach,
        overshoot_pct=ov,
        settling_s=ts,
        limit_cycle_pct=float(fig["cycle_pct"][j]),
        steady_pct=steady,
    )


def run_study(
    default: GainSet,
    *,
    rig: RigConfig,
    laws: Sequence[str] = ("ntsmc",),
    model: Fopdt = NOMINAL,
    per_plant: bool = False,
    quick: bool = False,
    seed: int = 1,
    progress: Callable[[str], None] | None = None,
) -> RealismStudy:
    start = time.perf_counter()
    plants = grid(quick=quick)
    summaries = []
    for ctl in controllers(default, laws=laws, model=model, per_plant=per_plant):
        if progress:
            progress(ctl.label)
        summaries.append(run_controller(ctl, plants, rig=rig, seed=seed))
    setup = {
        "plants": len(plants),
        "quick": quick,
        "steps_pct": list(STEPS_PCT),
        "hold_s": HOLD_S,
        "rig": rig.name,
        "seed": seed,
        "default_gains": default.name,
        "reference_model": None
        if per_plant
        else {"gain": model.gain, "tau_s": model.tau_s, "dead_time_s": model.dead_time_s},
        "per_plant": per_plant,
        "limit_cycle_pct": LIMIT_CYCLE_PCT,
    }
    return RealismStudy(summaries, setup, time.perf_counter() - start)


# --- tables -----------------------------------------------------------------------------------

STEP_NAMES = ("0→25", "25→35", "35→55", "55→70")
SUMMARY_COLUMNS = (
    "controller",
    "limit cycles",
    "worst ±%",
    *(f"Ov {s} max %" for s in STEP_NAMES),
    "Ts max s per step",
    "steady max %",
)
PLANT_COLUMNS = ("plant", "Ov % per step", "Ts s per step", "cycle ±%", "steady %")


def summary_rows(study: RealismStudy) -> list[list[str]]:
    rows = []
    for s in study.summaries:
        d = s.summary()
        cells = [d["controller"], f"{d['limit_cycles']} / {d['plants']}",
                 cell(d["worst_limit_cycle_pct"], 2)]  # fmt: skip
        steps = [d[f"step{n + 1}"] for n in range(len(STEPS_PCT))]
        cells += [f"{cell(st['overshoot_max_pct'])} ({st['judged']})" for st in steps]
        cells.append(" / ".join(f"{st['unsettled']} not settled" if st["unsettled"]
                                else cell(st["settling_max_s"], 0) for st in steps))  # fmt: skip
        cells.append(cell(d["worst_steady_pct"], 2))
        rows.append(cells)
    return rows


def plant_rows(summary: RealismSummary) -> list[list[str]]:
    rows = []
    for p in summary.plants:
        pairs = zip(p.overshoot_pct, p.reachable, strict=True)
        ov = [cell(x) if ok else "unreachable" for x, ok in pairs]
        ts = [("not settled" if x is None else cell(x, 0)) if ok else "—"
              for x, ok in zip(p.settling_s, p.reachable, strict=True)]  # fmt: skip
        rows.append([p.plant, " / ".join(ov), " / ".join(ts), cell(p.limit_cycle_pct, 2),
                     cell(p.steady_pct, 2)])  # fmt: skip
    return rows


NOTES = (
    "√h and FOPDT tanks identified as Eq 29 (K 0.64, T 35 s, L 4 s) × pump dead zone × VFD "
    "ramp × sensor noise; staircase 0 → 25 → 35 → 55 → 70 % (400 s each), 100 ms, batch "
    "simulator. Ov in % of the step on the level smoothed over 1 s, (n) plants judged: a "
    "step beyond the pump's 5 V is unreachable and not judged. Ts into ±2 % of the step. "
    "Limit cycle: half peak-to-peak of the raw level over the last 200 s of each step, above "
    "0.5 % of span. Steady: the largest |5 s mean of e| in the last 100 s of each reachable "
    "step (% of span). The PI references run on tankctl's PID law."
)


def _md_table(columns: Sequence[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(columns) + " |", "|---|" + "---:|" * (len(columns) - 1)]
    return lines + ["| " + " | ".join(r) + " |" for r in rows]


def markdown(study: RealismStudy, *, plants: bool = True) -> str:
    lines = _md_table(SUMMARY_COLUMNS, summary_rows(study))
    if plants:
        for s in study.summaries:
            lines += ["", f"**{s.label}**", "", *_md_table(PLANT_COLUMNS, plant_rows(s))]
    return "\n".join(lines) + "\n\n" + NOTES + "\n"
