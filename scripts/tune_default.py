"""The search that produced the shipped default NTSMC gains (config/gains/default.yaml).

The objective of ``tankctl.batch.tune`` (what ``tankctl tune`` minimises) on the
``paper-load`` profile, over a nominal plant and the hardest corners of the 44-plant
grid (docs/control.md), plus hinge penalties at the specification:

- on the nominal plant (Eq 29): 2·max(0, x/limit − 1) for IAE vs target (49 V·s),
  each overshoot (4.5 %), each settling (55 s), the load recovery (55 s), TV (0.095 V/s);
- on every other plant: 10·max(0, overshoot/22 % − 1) per step (the grid's 25 % bound).

    python scripts/tune_default.py --start GAINS.yaml --budget 400 --popsize 16 -o OUT.yaml

The shipped set came from stage 1 alone (``--plain``: the tankctl tune objective, no
hinges) from the PI-derived start (``--start pi``: Kc 4 V/V, Ti 20 s, Td 2 s on
tuned-robust's other laws); stage 2 (the hinges) did not improve on it:

    python scripts/tune_default.py --start pi --plain --plants \
        fopdt-0.64-35-4:4,fopdt-0.85-25-8,fopdt-0.64-50-8,fopdt-0.85-35-2,\
tank-0.64-35-8,tank-0.85-35-4 --budget 480 --popsize 16 --sigma 0.12 -o OUT.yaml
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
from tankctl.batch.tune import Study, Weights, space_for, start_values, tune
from tankctl.config import GainSet, NtsmcGains, load_gains, load_profile, load_rig

NOMINAL_LIMITS = {
    "iae_target": 49.0,
    "ov0_pct": 4.5,
    "ov1_pct": 4.5,
    "ts0_s": 55.0,
    "ts1_s": 55.0,
    "rec0_s": 55.0,
    "tv_per_s": 0.095,
}
ROBUST_OVERSHOOT_PCT = 22.0
HINGE = 2.0
ROBUST_HINGE = 10.0
PLANTS = (
    "fopdt-0.64-35-4:4,tank-0.64-35-8,fopdt-0.85-25-8,fopdt-0.64-50-8,"
    "tank-0.85-35-4,fopdt-0.85-50-8"
)


class SpecStudy(Study):
    """Study whose cost adds the hinges of the module doc (plant 0 is the nominal one)."""

    def evaluate(self, candidates: Sequence[GainSet]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        base, m = super().evaluate(candidates)
        duration = self.profile.duration_s or 0.0
        hinge = np.zeros(m["iae_target"].shape)  # (plants, candidates, seeds)
        for key, limit in NOMINAL_LIMITS.items():
            v = np.where(np.isfinite(m[key][0]), m[key][0], duration)
            hinge[0] += HINGE * np.maximum(0.0, v / limit - 1.0)
        for key in ("ov0_pct", "ov1_pct"):
            v = np.where(np.isfinite(m[key][1:]), m[key][1:], 1e3)
            hinge[1:] += ROBUST_HINGE * np.maximum(0.0, v / ROBUST_OVERSHOOT_PCT - 1.0)
        w = (
            np.ones(hinge.shape[0])
            if self.plant_weights is None
            else np.asarray(self.plant_weights)
        )
        extra = (w[:, None] * hinge.mean(axis=2)).sum(axis=0) / w.sum()
        return base + extra, m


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


def with_reference(base: GainSet) -> GainSet:
    """``base`` with NTSMC's reference model set to Eq 29 (docs/control.md)."""
    assert base.ntsmc is not None
    section = dataclasses.replace(
        base.ntsmc,
        reference_gain=0.64,
        reference_tau_s=35.0,
        reference_dead_time_s=4.0,
        reference_lag_s=3.0,
        reference_headroom_v=0.5,
        setpoint_weight=1.0,
        feedforward_weight=0.0,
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
    p.add_argument(
        "--reference",
        action="store_true",
        help="start with the Eq 29 reference model on (K 0.64, T 35 s, L 4 s, λ 3 s, 0.5 V)",
    )
    p.add_argument("-o", "--output", required=True)
    args = p.parse_args()
    base = pi_start() if args.start == "pi" else load_gains(args.start)[0]
    if args.reference:
        base = with_reference(base)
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
        "tool": "scripts/tune_default.py (tankctl.batch.tune objective + specification hinges)",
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
            "formula": "tankctl.batch.tune objective (docs/control.md) + 2*max(0, x/limit - 1) "
            "on the nominal plant for "
            + ", ".join(f"{k} {v:g}" for k, v in NOMINAL_LIMITS.items())
            + f" and 10*max(0, overshoot/{ROBUST_OVERSHOOT_PCT:g} % - 1) per step on the others",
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
        description="default: NTSMC tuned on what an engineer judges, robust over the "
        "44-plant grid (docs/control.md); 'paper' reproduces Table 1",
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
