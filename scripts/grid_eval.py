"""The 44-plant robustness grid of docs/control.md on the batch simulator.

36 FOPDT plants K ∈ {0.45, 0.64, 0.85} × T ∈ {25, 35, 50} s × L ∈ {2, 4, 6, 8} s and
8 √h tanks calibrated (by the 3.5 V step) to K/T/L; the paper protocol; per plant the
overshoot of each step (% of the step), settling, and the limit cycle (half peak-to-
peak of the level over the last 200 s). Where K·5 V cannot reach 50 % only the first
step is judged.

    python scripts/grid_eval.py --controller ntsmc --gains default [--gains paper ...]
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

import numpy as np

from tankctl.batch.judge import judge
from tankctl.batch.sim import simulate_batch
from tankctl.config import (
    FopdtPlant,
    GainSet,
    Plant,
    TorricelliPlant,
    load_gains,
    load_profile,
    load_rig,
)
from tankctl.core.units import SPAN_V
from tankctl.experiments.robustness import GRID_K, GRID_L, GRID_T, SQRT_H

TANKS = SQRT_H  # the eight √h tanks: one list, the study command's


CYCLE_WINDOWS_S = ((400.0, 600.0), (850.0, 1000.0))
"""Where the paper protocol is judged for a limit cycle: the 200 s before the second
step, and the end once the measurement offset (800–810 s) has been answered."""


def grid() -> list[tuple[str, Plant, float]]:
    """(name, plant, K) of the 44 plants."""
    out: list[tuple[str, Plant, float]] = []
    for k in GRID_K:
        for t in GRID_T:
            for td in GRID_L:
                out.append(
                    (f"fopdt-{k:g}-{t:g}-{td:g}", FopdtPlant(gain=k, tau_s=t, dead_time_s=td), k)
                )
    for k, t, td in TANKS:
        plant = TorricelliPlant(identified_gain=k, identified_tau_s=t, identified_dead_time_s=td)
        out.append((f"tank-{k:g}-{t:g}-{td:g}", plant, k))
    return out


def evaluate(
    law: str, gains: Sequence[GainSet], profile_name: str = "paper", seeds: Sequence[int] = (1,)
) -> dict[str, Any]:
    """Per gain set: the judge metrics over the grid and the summary figures."""
    profile, _ = load_profile(profile_name)
    rig, _ = load_rig("sim")
    plants = grid()
    res = simulate_batch(
        law, list(gains), [p for _, p, _ in plants], list(seeds), rig=rig, profile=profile
    )
    m = judge(
        res,
        offset_starts_s=[d.t_s for d in profile.disturbances],
        cycle_windows_s=CYCLE_WINDOWS_S if profile_name == "paper" else None,
    )
    n_p, n_g, n_s = res.shape
    last = max(s.pct for s in profile.setpoints)
    reach = np.array([k * 5.0 >= last / 100.0 * SPAN_V for _, _, k in plants])
    out: dict[str, Any] = {"plants": [n for n, _, _ in plants], "reach": reach, "metrics": m}
    summaries = []
    for j in range(n_g):

        def col(key: str, j: int = j) -> np.ndarray:
            return np.asarray(m[key]).reshape(n_p, n_g, n_s)[:, j, :].max(axis=1)

        ov0, ov1 = col("ov0_pct"), col("ov1_pct")
        ovs = np.concatenate([ov0, ov1[reach]])
        cyc = col("cycle_pct")
        ts0, ts1 = col("ts0_s"), col("ts1_s")
        summaries.append(
            {
                "limit_cycles": int(np.sum(cyc > 0.5)),
                "worst_cycle_pct": float(cyc.max()),
                "worst_cycle_plant": out["plants"][int(np.argmax(cyc))],
                "max_overshoot_pct": float(ovs.max()),
                "worst_overshoot_plant": out["plants"][
                    int(np.argmax(np.maximum(ov0, np.where(reach, ov1, 0))))
                ],
                "median_overshoot_pct": float(np.median(ovs)),
                "steps_over_25pct": int(np.sum(ovs > 25.0)),
                "median_ts0_s": float(np.nanmedian(ts0)),
                "median_ts1_s": float(np.nanmedian(ts1[reach])),
                "unsettled": int(np.sum(~np.isfinite(ts0)) + np.sum(~np.isfinite(ts1[reach]))),
            }
        )
    out["summary"] = summaries
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--controller", default="ntsmc")
    p.add_argument("--gains", action="append", default=None, metavar="NAME|PATH")
    p.add_argument("--profile", default="paper")
    p.add_argument("--per-plant", action="store_true", help="print a row per plant")
    args = p.parse_args()
    names = args.gains or ["default"]
    gains = [load_gains(n)[0] for n in names]
    out = evaluate(args.controller, gains, args.profile)
    m = out["metrics"]
    n_p = len(out["plants"])
    for j, (name, s) in enumerate(zip(names, out["summary"], strict=True)):
        print(
            f"{args.controller} --gains {name}: "
            + ", ".join(
                f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in s.items()
            )
        )
        if args.per_plant:
            for i, plant in enumerate(out["plants"]):
                row = {
                    k: float(np.asarray(v).reshape(n_p, len(names), -1)[i, j].max())
                    for k, v in m.items()
                }
                ov1 = row["ov1_pct"] if out["reach"][i] else float("nan")
                print(
                    f"  {plant:18s} ov {row['ov0_pct']:5.1f}/{ov1:5.1f} %"
                    f"  ts {row['ts0_s']:6.1f}/{row['ts1_s']:6.1f} s"
                    f"  cycle {row['cycle_pct']:.2f} %"
                    f"  IAE {row['iae_target']:.1f}  TV {row['tv_per_s']:.3f}"
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
