"""The comparison table of docs/control.md on the batch simulator (lock-step, default
sensor chain, 100 ms), from the same FOPDT model for the textbook PI rows.

Rows: NTSMC with the default and the paper gains, tankctl's PID (default gain set),
SIMC PI (Kc = T/(K(τc+θ)), Ti = min(T, 4(τc+θ)), τc = θ), λ-PI (Kc = T/(K(λ+θ)),
Ti = T, λ = 3θ), both with back-calculation anti-windup (T_t = Ti), and the
time-optimal limit (5 V, then u = r/K at the moment the level will reach r).
Columns: IAE against the target (V·s), overshoot and settling of both steps (level
smoothed over 1 s, ±2 % of the step) and TV of u on the paper protocol; the recovery
from the −0.5 V load of ``paper-load`` (back within ±0.2 % of span).

    python scripts/control_table.py [--gains default] [--plant fopdt-0.64-35-4]
    python scripts/control_table.py --write-docs   # rewrite the tables of docs/control.md, README
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np

from tankctl.batch.judge import judge
from tankctl.batch.plantset import parse_plants
from tankctl.batch.sim import simulate_batch
from tankctl.config import (
    FopdtPlant,
    GainSet,
    PidGains,
    SimHardware,
    load_gains,
    load_profile,
    load_rig,
)
from tankctl.core.docblock import write_block
from tankctl.core.units import pct_to_v
from tankctl.hal.scaling import to_reading
from tankctl.hal.sim.plants import Fopdt
from tankctl.hal.sim.sensor import SensorChain


def simc_pi(k: float, t: float, theta: float) -> PidGains:
    tau_c = theta
    kc = t / (k * (tau_c + theta))
    ti = min(t, 4.0 * (tau_c + theta))
    return PidGains(kp=kc, ki=kc / ti, kd=0.0, tracking_s=ti)


def lambda_pi(k: float, t: float, theta: float) -> PidGains:
    lam = 3.0 * theta
    kc = t / (k * (lam + theta))
    return PidGains(kp=kc, ki=kc / t, kd=0.0, tracking_s=t)


def time_optimal(
    plant: FopdtPlant,
    setpoints: list[tuple[float, float]],
    duration_s: float,
    offset_s: tuple[float, float] = (800.0, 810.0),
    offset_pct: float = 1.2,
) -> dict[str, float]:
    """5 V until the level will reach r, then u = r/K, open loop, read through the sim
    rig's sensor chain (noise, 12-bit ADC) with the paper's measurement offset."""
    dt = 0.1
    n = math.floor(duration_s / dt + 1e-9) + 1
    model = Fopdt(plant, dt)
    k, t = plant.gain, plant.tau_s
    u = np.zeros(n)
    level = np.zeros(n)
    target = np.zeros(n)
    sp = sorted(setpoints)
    start = 0.0  # each step starts from the previous target, at rest
    for (t0, pct), nxt in zip(sp, [*sp[1:], (duration_s + dt, 0.0)], strict=True):
        r = pct_to_v(pct)
        k0 = round(t0 / dt)
        k1 = min(n, round(nxt[0] / dt))
        # Full pump for t1 s: the first-order part reaches r when 5K − (5K − θ0)e^(−t1/T) = r.
        t1 = -t * math.log((5.0 * k - r) / (5.0 * k - start))
        for j in range(k0, k1):
            u[j] = 5.0 if (j - k0) * dt < t1 - 1e-9 else r / k
            target[j] = r
        start = r
    rig, _ = load_rig("sim")
    assert isinstance(rig.hardware, SimHardware)
    sensor = SensorChain(rig.hardware.sensor, rig.hardware.seed)
    measured = np.zeros(n)
    for j in range(n):
        level[j] = model.step(u[j - 1]) if j > 0 else 0.0
        seen = level[j] + (pct_to_v(offset_pct) if offset_s[0] <= j * dt < offset_s[1] else 0.0)
        reading = to_reading(sensor.ai_volts(sensor.transmitter_ma(seen)), rig.scaling)
        measured[j] = reading.level_v
    e = target - measured
    return {"iae_target": float(np.sum(np.abs(e)) * dt), "tv_per_s": float("nan")}


def rows(gains_name: str, plant_name: str) -> list[tuple[str, dict[str, float]]]:
    rig, _ = load_rig("sim")
    paper, _ = load_profile("paper")
    loaded, _ = load_profile("paper-load")
    (plant_entry,) = parse_plants(plant_name)
    plant = plant_entry[1]
    default, _ = load_gains(gains_name)
    table_gains, _ = load_gains("paper")
    model = plant if isinstance(plant, FopdtPlant) else FopdtPlant()
    k, t, theta = model.gain, model.tau_s, model.dead_time_s
    out: list[tuple[str, dict[str, float]]] = []

    def run(law: str, gain_sets: list[GainSet]) -> list[dict[str, float]]:
        """One row per gain set: the law's rows share a batch (run j is gain set j; the
        batch runs every element alone, lock-step: the figures do not depend on it)."""
        res = simulate_batch(law, gain_sets, [plant], rig=rig, profile=paper)
        m = judge(res, offset_starts_s=[d.t_s for d in paper.disturbances])
        load = simulate_batch(law, gain_sets, [plant], rig=rig, profile=loaded)
        ml = judge(
            load,
            load_starts_s=[d.t_s for d in loaded.loads],
            offset_starts_s=[d.t_s for d in loaded.disturbances],
        )
        per_set = []
        for j in range(len(gain_sets)):
            row = {key: float(v[j]) for key, v in m.items()}
            row["rec0_s"] = float(ml["rec0_s"][j])
            row["loaddev0_pct"] = float(ml["loaddev0_pct"][j])
            per_set.append(row)
        return per_set

    ntsmc = run("ntsmc", [default, table_gains])
    pid = run(
        "pid",
        [
            default,
            dataclasses.replace(default, pid=simc_pi(k, t, theta)),
            dataclasses.replace(default, pid=lambda_pi(k, t, theta)),
        ],
    )
    out.append((f"NTSMC `{gains_name}`", ntsmc[0]))
    out.append(("NTSMC `paper` (Table 1)", ntsmc[1]))
    out.append((f"tankctl PID (`{gains_name}`)", pid[0]))
    out.append(("SIMC PI (τc = θ)", pid[1]))
    out.append(("λ-PI (λ = 3θ)", pid[2]))
    if isinstance(plant, FopdtPlant):
        opt = time_optimal(
            plant, [(s.t_s, s.pct) for s in paper.setpoints], paper.duration_s or 1000.0
        )
        out.append(("time-optimal limit (5 V, then r/K)", opt))
    return out


def fmt(v: float | None, spec: str, unit: str = "") -> str:
    return "—" if v is None or not math.isfinite(v) else format(v, spec) + unit


ROOT = Path(__file__).resolve().parent.parent
COMMAND = "python scripts/control_table.py --write-docs"
DOCS = ("docs/control.md", "README.md")
"""The docs holding this table, each in a block generated by COMMAND (the defaults)."""


def table(gains_name: str = "default", plant_name: str = "fopdt-0.64-35-4") -> str:
    """The comparison table as Markdown."""
    lines = [
        "| law | IAE vs target V·s | overshoot 0→40 / 40→50 | settling 0→40 / 40→50 "
        "| TV of u V/s | load −0.5 V: recovery to ±0.2 % / peak |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in rows(gains_name, plant_name):
        g = r.get
        lines.append(
            f"| {name} | {fmt(g('iae_target'), '.1f')} "
            f"| {fmt(g('ov0_pct'), '.1f', ' %')} / {fmt(g('ov1_pct'), '.1f', ' %')} "
            f"| {fmt(g('ts0_s'), '.0f', ' s')} / {fmt(g('ts1_s'), '.0f', ' s')} "
            f"| {fmt(g('tv_per_s'), '.3f')} "
            f"| {fmt(g('rec0_s'), '.0f', ' s')} / {fmt(g('loaddev0_pct'), '.2f', ' %')} |"
        )
    return "\n".join(lines) + "\n"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--gains", default="default")
    p.add_argument("--plant", default="fopdt-0.64-35-4")
    p.add_argument(
        "--write-docs",
        action="store_true",
        help=f"rewrite the generated table in {', '.join(DOCS)} (default gains and plant)",
    )
    args = p.parse_args()
    if args.write_docs:
        body = table()
        for doc in DOCS:
            changed = write_block(ROOT / doc, COMMAND, body)
            print(f"{doc}: {'rewritten' if changed else 'unchanged'}")
        return 0
    print(table(args.gains, args.plant), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
