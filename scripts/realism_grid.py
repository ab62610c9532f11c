"""A gain set on the realism grid of issue 21: √h and FOPDT tanks (identified as Eq 29)
× pump dead zone {0, 0.5, 1.0 V} × VFD ramp {none, 0.5, 0.25 V/s} × noise {2, 5 mV},
staircase 0 → 25 → 35 → 55 → 70 % (400 s each), batch simulator, 100 ms.

Per plant: overshoot of each step (% of the step, level smoothed over 1 s), settling into
±2 % of the step, the half peak-to-peak of the level over the last 200 s of each step
(limit cycle), and the largest |5 s mean of e| before each step (steady). A step whose
target needs more than the pump's 5 V on that plant is marked unreachable.

    python scripts/realism_grid.py [--gains default]
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import time

import numpy as np

from tankctl.batch.judge import judge
from tankctl.batch.sim import simulate_batch
from tankctl.config import (
    ActuatorSim,
    FopdtPlant,
    Plant,
    Profile,
    SetpointChange,
    SimHardware,
    TorricelliPlant,
    load_gains,
    load_rig,
)
from tankctl.hal.sim.actuator import effective_v
from tankctl.hal.sim.plants import torricelli_constants

STEPS_PCT = (25.0, 35.0, 55.0, 70.0)
HOLD_S = 400.0
DEAD_ZONES_V = (0.0, 0.5, 1.0)
RAMPS_V_PER_S = (0.0, 0.5, 0.25)
NOISES_V = (0.002, 0.005)


def steady_input_v(plant: Plant, drive: ActuatorSim, level_pct: float) -> float:
    """The command that holds ``level_pct`` (inf: beyond the pump)."""
    h = level_pct / 20.0
    if isinstance(plant, FopdtPlant):
        flow = h / plant.gain
    else:
        assert isinstance(plant, TorricelliPlant)
        _, k_pump, k_valve, _ = torricelli_constants(plant)
        flow = k_valve * h**0.5 / k_pump
    fs, dz = drive.full_scale_v, drive.dead_zone_v
    u = dz + flow * (fs - dz) / fs if dz > 0.0 else flow
    return u if effective_v(min(u, 5.0), dz, fs) >= flow - 1e-12 and u <= 5.0 else float("inf")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--gains", default="default")
    args = p.parse_args()
    gains = load_gains(args.gains)[0]
    base = load_rig("sim")[0]
    hw = base.hardware
    assert isinstance(hw, SimHardware)
    profile = Profile(
        name="staircase",
        duration_s=HOLD_S * len(STEPS_PCT),
        setpoints=tuple(SetpointChange(i * HOLD_S, pct) for i, pct in enumerate(STEPS_PCT)),
    )
    kinds: list[Plant] = [FopdtPlant(), TorricelliPlant()]
    windows = tuple(((i + 1) * HOLD_S - 200.0, (i + 1) * HOLD_S - 0.1) for i in range(4))
    start = time.perf_counter()
    print(
        "| plant | dz V | ramp V/s | noise mV | overshoot % per step | settling s per step "
        "| limit cycle % | steady % |"
    )
    print("|---|---|---|---|---|---|---|---|")
    worst_ov = worst_cycle = 0.0
    for noise in NOISES_V:
        rig = dataclasses.replace(
            base,
            hardware=dataclasses.replace(
                hw, sensor=dataclasses.replace(hw.sensor, noise_rms_v=noise)
            ),
        )
        combos = list(itertools.product(kinds, DEAD_ZONES_V, RAMPS_V_PER_S))
        plants = [c[0] for c in combos]
        drives = [ActuatorSim(dead_zone_v=dz, ramp_v_per_s=rp) for _, dz, rp in combos]
        run = simulate_batch("ntsmc", [gains], plants, rig=rig, profile=profile, actuators=drives)
        fig = judge(run, cycle_windows_s=windows)
        for i, (plant, dz, rp) in enumerate(combos):
            ov, ts = [], []
            for s, pct in enumerate(STEPS_PCT):
                if not np.isfinite(steady_input_v(plant, drives[i], pct)):
                    ov.append("unreachable")
                    ts.append("—")
                    continue
                o = float(fig[f"ov{s}_pct"][i])
                t = float(fig[f"ts{s}_s"][i])
                worst_ov = max(worst_ov, o)
                ov.append(f"{o:.1f}")
                ts.append("not settled" if np.isnan(t) else f"{t:.0f}")
            cycle = float(fig["cycle_pct"][i])
            worst_cycle = max(worst_cycle, cycle)
            print(
                f"| {plant.model} | {dz:g} | {rp:g} | {noise * 1e3:g} | {' / '.join(ov)} "
                f"| {' / '.join(ts)} | {cycle:.2f} | {float(fig['steady_pct'][i]):.2f} |"
            )
    print(
        f"\nworst overshoot {worst_ov:.1f} %, worst half peak-to-peak {worst_cycle:.2f} %; "
        f"{len(kinds) * 9 * 2} plants in {time.perf_counter() - start:.0f} s"
    )


if __name__ == "__main__":
    main()
