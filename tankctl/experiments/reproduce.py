"""The paper's experiments in lock-step: every case the tables need, run in-process on
the virtual tank (same runtime, rig, safety and laws as ``tankctl run --speed max``),
then the tables built from their metrics."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from tankctl.analysis.steps import (
    Options,
    RunInfo,
    RunMetrics,
    analyze,
    disturbances_from_config,
    limits_from_config,
    plant_name,
)
from tankctl.analysis.tables import (
    PLANTS,
    REFERENCE_PI,
    TABLES,
    Case,
    Table,
    TableSpec,
    all_cases,
)
from tankctl.config import GainSet, SimHardware


@dataclass
class CaseRun:
    case: Case
    metrics: RunMetrics
    samples: dict[str, np.ndarray]
    seconds: float
    """Wall time of the simulation and its metrics."""
    steps: list[tuple[float, float]] = field(default_factory=list)
    """(t_s, setpoint %) the run had."""
    disturbances: list[tuple[float, float, float]] = field(default_factory=list)
    """(t_s, duration_s, level %) of its level disturbances."""
    plant: str = ""
    """The sim plant in words (from the resolved config)."""
    limits_v: tuple[float, float] = (0.0, 5.0)


@dataclass
class Reproduction:
    runs: list[CaseRun]
    tables: list[Table]
    seconds: float
    options: Options
    setup: dict[str, str] = field(default_factory=dict)

    def results(self) -> dict[Case, RunMetrics]:
        return {r.case: r.metrics for r in self.runs}


def run_case(case: Case, options: Options, *, seed: int | None = None) -> CaseRun:
    from tankctl.runtime.lockstep import sim_plan, simulate

    start = time.perf_counter()
    plant = PLANTS[case.plant]
    gains = reference_pi(case.gains) if case.gains in REFERENCE_PI else case.gains
    plan = sim_plan(controller=case.law, gains=gains, profile=plant.profile, seed=seed)
    sim = simulate(plan)
    # From the resolved config, as `tankctl analyze` reads it from a run's log.
    config = plan.resolved()
    info = RunInfo(
        label=case.label,
        controller=case.law,
        gains=case.gains,
        plant=plant_name(config),
        profile=plant.profile,
        backend="sim",
        period_s=plan.run.period_s,
    )
    metrics = analyze(
        sim.samples,
        steps=plan.setpoints,
        disturbances=disturbances_from_config(config),
        limits=limits_from_config(config),
        options=options,
        info=info,
        dropped=sim.result.dropped,
    )
    from tankctl.analysis.figure import disturbances_of

    return CaseRun(
        case,
        metrics,
        sim.samples,
        time.perf_counter() - start,
        steps=list(plan.setpoints),
        disturbances=disturbances_of(config),
        plant=plant_name(config),
        limits_v=limits_from_config(config),
    )


def reference_pi(name: str) -> GainSet:
    """The SIMC or λ PI computed from the nominal model file (config/models/eq29.yaml)."""
    from tankctl.analysis.identify import Fopdt
    from tankctl.analysis.model_file import load_model
    from tankctl.analysis.model_gains import lambda_pi, simc_pi

    model, _ = load_model("eq29")
    p = model.plant
    fopdt = Fopdt(p.gain, p.tau_s, p.dead_time_s)
    pid = simc_pi(fopdt) if name == "simc-pi" else lambda_pi(fopdt)
    return GainSet(name=name, description=f"{REFERENCE_PI[name]} from {model.name}", pid=pid)


def reproduce(
    specs: Sequence[TableSpec] = TABLES,
    *,
    options: Options | None = None,
    seed: int | None = None,
    jobs: int = 1,
) -> Reproduction:
    """Run every case the tables need (on ``jobs`` processes) and build the tables."""
    from tankctl.batch.parallel import map_jobs

    opts = options or Options()
    start = time.perf_counter()
    runs = map_jobs(partial(run_case, options=opts, seed=seed), all_cases(specs), jobs)
    results = {r.case: r.metrics for r in runs}
    tables = [table for spec in specs for table in spec.build(results)]
    return Reproduction(runs, tables, time.perf_counter() - start, opts, setup=_setup(seed))


def _setup(seed: int | None) -> dict[str, str]:
    from tankctl.config import load_rig

    rig, path = load_rig("sim")
    hw = rig.hardware
    assert isinstance(hw, SimHardware)
    sensor = hw.sensor
    return {
        "rig": f"{rig.name} ({path.name}): {rig.description}",
        "sensor": f"{sensor.noise_rms_v * 1000:g} mV rms noise, {sensor.bits}-bit AI on "
        f"{sensor.ai_min_v:g}..{sensor.ai_max_v:g} V",
        "seed": str(hw.seed if seed is None else seed),
        "period": "0.1 s, lock-step (virtual clock)",
        "plants": "; ".join(f"{p.key}: {p.label} (profile {p.profile})" for p in PLANTS.values()),
    }
