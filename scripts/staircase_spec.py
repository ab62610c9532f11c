"""Judge a logged setpoint staircase against the commissioning specification per step
(docs/commissioning.md, "Tune judged per step"): overshoot ≤ 5 %, settling within
T + 6·t_d of the step's local model (the model file's per-point table) plus the
ramp's travel, steady within ±0.5 %, no limit cycle over ±0.5 %.

    python scripts/staircase_spec.py runs/RUN.mcap m.yaml --ramp 0.5

The steps are the log's setpoint events; --ramp is the drive's slew (V/s, 0: none).
"""

from __future__ import annotations

import argparse
import sys

from tankctl.analysis.model_file import load_model
from tankctl.analysis.steps import steps_from_events
from tankctl.batch.stairs import render_rows, rows_from_run, step_limits
from tankctl.log.read import read_run


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("log", help="the run's MCAP log")
    p.add_argument("model", help="the staircase model file (tankctl identify --run -o)")
    p.add_argument("--ramp", type=float, default=0.0, metavar="V_PER_S", help="drive slew")
    args = p.parse_args(argv)
    data = read_run(args.log)
    mf, _ = load_model(args.model)
    steps = steps_from_events(data.events)
    if not steps or not mf.points:
        print("need setpoint events in the log and a per-point table in the model file")
        return 2
    limits = step_limits(mf, steps, args.ramp)
    rows = rows_from_run(data.samples, limits, float(data.samples["t_s"][-1]))
    table = render_rows(rows)
    widths = [max(len(r[i]) for r in table) for i in range(len(table[0]))]
    for r in table:
        print("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))
    met = sum(r.met for r in rows)
    print(f"specification met at {met} of {len(rows)} steps")
    return 0 if met == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
