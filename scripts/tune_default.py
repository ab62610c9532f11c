"""The search that produced the shipped default NTSMC gains (config/gains/default.yaml).

The specification as the cost, on the ``paper-load`` profile (docs/control.md): plant 0
is the nominal one (Eq 29), judged by the ``tankctl.batch.tune`` objective plus
10·max(0, x/limit − 1) for IAE vs target (52 V·s on paper-load ≈ 50 on paper), each
overshoot (4.5 %), each settling (55 s), the load recovery (55 s) and TV (0.095 V/s);
every other plant (the grid's hard corners) only by its bounds: 10·max(0,
overshoot/22 % − 1) per step and 10·max(0, cycle/0.4 % − 1).

The shipped set (the reference-model default):

    python scripts/tune_default.py --start reference --plants fopdt-0.64-35-4,\
fopdt-0.85-25-8,tank-0.64-35-8,tank-0.85-35-4,fopdt-0.64-50-8,fopdt-0.85-35-2,\
fopdt-0.85-50-8 --budget 400 --popsize 16 --sigma 0.03 --seed 1 -o OUT.yaml

``--start reference``: NTSMC as a PI with derivative (Kc 3.5 V/V, Ti 16 s) behind the
Eq 29 reference model (λ 20 s, κ 1) with a 0.3 s level filter; ``--start pi``: the
previous default's start (no reference); ``--plain``: the tune objective alone, as the
previous default was searched.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tankctl.batch import gainfile
from tankctl.batch.plantset import parse_weighted_plants
from tankctl.batch.tune import Study, Weights, run_cost, space_for, start_values, tune
from tankctl.config import GainSet, NtsmcGains, load_gains, load_profile, load_rig

NOMINAL_LIMITS = {
    "iae_target": 52.0,  # on paper-load: the load adds ~3 V·s to the paper protocol's ≤ 50
    "ov0_pct": 4.5,
    "ov1_pct": 4.5,
    "ts0_s": 55.0,
    "ts1_s": 55.0,
    "rec0_s": 55.0,
    "tv_per_s": 0.095,
}
ROBUST_OVERSHOOT_PCT = 22.0
ROBUST_CYCLE_PCT = 0.4
HINGE = 10.0
IAE_HINGE = 10.0
"""IAE is the one nominal limit the grid's bounds fight (a faster answer overshoots more
on the high-gain, long-dead-time corners); 50 here found nothing better in 144
evaluations than the shipped set (docs/control.md, "What did not work")."""
PLANTS = (
    "fopdt-0.64-35-4:4,tank-0.64-35-8,fopdt-0.85-25-8,fopdt-0.64-50-8,"
    "tank-0.85-35-4,fopdt-0.85-50-8"
)


class SpecStudy(Study):
    """The specification as the cost (plant 0 is the nominal one): the tune objective on
    the nominal plant, plus 10·max(0, x/limit − 1) for each nominal limit, and on every
    other plant for each step's overshoot (22 %) and the limit cycle (0.4 % half p-p).
    The other plants only have to meet their bounds; how fast they are does not count."""

    def evaluate(self, candidates: Sequence[GainSet]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        _, m = super().evaluate(candidates)
        duration = self.profile.duration_s or 0.0
        nominal = run_cost({k: v[0] for k, v in m.items()}, self.weights, duration)
        hinge = np.zeros(m["iae_target"].shape)  # (plants, candidates, seeds)
        for key, limit in NOMINAL_LIMITS.items():
            v = np.where(np.isfinite(m[key][0]), m[key][0], duration)
            weight = IAE_HINGE if key == "iae_target" else HINGE
            hinge[0] += weight * np.maximum(0.0, v / limit - 1.0)
        for key in ("ov0_pct", "ov1_pct"):
            v = np.where(np.isfinite(m[key][1:]), m[key][1:], 1e3)
            hinge[1:] += HINGE * np.maximum(0.0, v / ROBUST_OVERSHOOT_PCT - 1.0)
        cyc = m["cycle_pct"][1:]
        hinge[1:] += HINGE * np.maximum(0.0, cyc / ROBUST_CYCLE_PCT - 1.0)
        return (nominal + hinge.sum(axis=0)).mean(axis=1), m


def pi_start(kc: float = 4.0, ti_s: float = 20.0, td_s: float = 2.0, k: float = 0.1) -> GainSet:
    """NTSMC as a PID (docs/control.md): h2 = Kc·C, K/Ω = 1/Ti, λa from Td; the other
    laws from tuned-robust."""
    base, _ = load_gains("tuned-robust")
    c, a = base.model.c, base.model.a
    kappa = 1.0 / ti_s
    section = NtsmcGains(
        h1=1e-7,
        h2=kc * c,
        h3=1e-5,
        h4=1e-5,
        k=k,
        omega=k / kappa,
        derivative_tau_s=4.0,
        setpoint_weight=0.8,
        tracking_s=5.0,
        model_weight_a=(kappa - kc * td_s * c) / a,
        model_weight_b=0.001,
    )
    return dataclasses.replace(base, ntsmc=section)


def reference_start() -> GainSet:
    """The start of the shipped default (docs/control.md): NTSMC as a PI with derivative
    (Kc 3.5 V/V, Ti 16 s, derivative on the measurement, filter τ 2 s) behind the Eq 29
    reference model (λ 20 s, no headroom, κ 1) and a 0.3 s level filter; the other laws
    from the shipped default."""
    base, _ = load_gains("default")
    assert base.ntsmc is not None
    ti_s, k = 16.0, 0.1
    section = dataclasses.replace(
        base.ntsmc,
        h1=1e-7,
        h2=0.016,  # Kc = h2/C = 3.5 V/V
        h3=1e-5,
        h4=1e-5,
        k=k,
        omega=k * ti_s,
        derivative_tau_s=2.0,
        setpoint_weight=1.0,
        tracking_s=5.0,
        model_weight_a=0.0016,
        model_weight_b=0.001,
        feedforward_weight=0.0,
        setpoint_tau_s=0.0,
        reference_gain=0.64,
        reference_tau_s=35.0,
        reference_dead_time_s=4.0,
        reference_lag_s=20.0,
        reference_headroom_v=0.001,
        reference_weight=1.0,
        level_tau_s=0.3,
    )
    return dataclasses.replace(base, ntsmc=section)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--start", required=True, help="gain set to start from (and the other laws)")
    p.add_argument("--plants", default=PLANTS)
    p.add_argument("--budget", type=int, default=400)
    p.add_argument("--popsize", type=int, default=16)
    p.add_argument("--sigma", type=float, default=0.15)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--plain", action="store_true", help="the tune objective without hinges")
    p.add_argument("-o", "--output", required=True)
    args = p.parse_args()
    starts = {"pi": pi_start, "reference": reference_start}
    base = starts[args.start]() if args.start in starts else load_gains(args.start)[0]
    rig, _ = load_rig("sim")
    profile, _ = load_profile("paper-load")
    weighted = parse_weighted_plants(args.plants)
    weights = Weights()
    study = (Study if args.plain else SpecStudy)(
        "ntsmc",
        base,
        [(n, pl) for n, pl, _ in weighted],
        [1],
        rig,
        profile,
        0.1,
        weights,
        [w for *_, w in weighted],
    )
    t0 = time.time()

    def progress(done: int, best: float) -> None:
        print(f"{time.time() - t0:6.0f} s  {done:4d} evaluations  best {best:.4f}", flush=True)

    result = tune(
        study,
        budget=args.budget,
        seed=args.seed,
        popsize=args.popsize,
        sigma0=args.sigma,
        progress=progress,
    )
    values = {k: gainfile.round_sig(v) for k, v in result.values.items()}
    tuned = study.gain_set(values)
    costs, metrics = study.evaluate([tuned])
    names = [n for n, _, _ in weighted]
    record: dict[str, Any] = {
        "tool": "scripts/tune_default.py (the specification as the cost: tankctl.batch.tune "
        "objective on the nominal plant + hinges)",
        "tankctl": gainfile.__version__,
        "git_commit": gainfile.git_commit(),
        "date_utc": gainfile.now_utc(),
        "command": " ".join(["python", *sys.argv]),
        "controller": "ntsmc",
        "profile": profile.name,
        "plants": names,
        "plant_weights": [w for *_, w in weighted],
        "seeds": [1],
        "rig": rig.name,
        "period_s": 0.1,
        "budget": args.budget,
        "seed": args.seed,
        "popsize": args.popsize,
        "optimizer": "CMA-ES (cma), log10 space, bounds "
        + ", ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in space_for("ntsmc", base).items()),
        "evaluations": result.evaluations,
        "generations": result.generations,
        "start": {k: gainfile.round_sig(v) for k, v in start_values(study).items()},
        "objective": {
            "formula": "the tankctl.batch.tune objective on the nominal plant "
            "(docs/control.md) + 10*max(0, x/limit - 1) on it for "
            + ", ".join(f"{k} {v:g}" for k, v in NOMINAL_LIMITS.items())
            + f" and 10*max(0, overshoot/{ROBUST_OVERSHOOT_PCT:g} % - 1) per step, "
            f"10*max(0, cycle/{ROBUST_CYCLE_PCT:g} % - 1) on the others",
            "weights": {k: getattr(weights, k) for k in weights.__dataclass_fields__},
            "value": float(costs[0]),
            "start_value": result.start_cost,
        },
        "metrics": {
            name: {
                key: (
                    None
                    if not math.isfinite(float(v[i, 0].mean()))
                    else gainfile.round_sig(float(v[i, 0].mean()))
                )
                for key, v in metrics.items()
            }
            for i, name in enumerate(names)
        },
    }
    out = Path(args.output)
    gain_set = gainfile.merged(base, "ntsmc", values, record, out.stem)
    gain_set = dataclasses.replace(
        gain_set,
        description="the run default: NTSMC behind a reference model of Eq 29, tuned to the "
        "specification, robust over the 44-plant grid (docs/control.md); 'paper' reproduces "
        "Table 1",
    )
    gainfile.write(out, gainfile.render(gain_set, gainfile.header(gain_set)))
    print(f"wrote {out}: cost {costs[0]:.4f} (start {result.start_cost:.4f})")
    for i, name in enumerate(names):
        row = {
            k: round(float(v[i, 0].mean()), 3)
            for k, v in metrics.items()
            if k in NOMINAL_LIMITS or k == "cycle_pct"
        }
        print(f"  {name}: {row}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
