"""``tankctl identify``: FOPDT from an open-loop step, two-point (Eq 28) and least squares."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "identify",
        help="fit a FOPDT to an open-loop step (from a log, or run one) and write a model file",
        description="Fit K, T, t_d of K·e^(-t_d·s)/(T·s + 1) to an open-loop output step with "
        "the paper's two-point method (Eq 28) and with least squares; print both with their "
        "fit error; write a model file (the sim's plant: block and the laws' model: A, B, C "
        "by the paper's reduction e^-Ls ≈ 1/(1+Ls)). The step comes from a log (an output "
        "step made in MANUAL) or is run with --run: MANUAL at --u0, step to --u1 at "
        "--step-at, every safety check active (lock-step on the virtual tank).",
    )
    p.add_argument("log", nargs="?", metavar="RUN.mcap", help="a log with a MANUAL output step")
    p.add_argument("--at", type=float, metavar="S", help="use the first output step at/after S")
    p.add_argument("--run", action="store_true", help="run the step test instead of reading a log")
    p.add_argument("--rig", metavar="NAME|PATH", help="rig for --run (default: sim)")
    p.add_argument("--profile", metavar="NAME|PATH", help="profile for --run (its plant, faults)")
    p.add_argument("--u0", type=float, default=0.0, metavar="V", help="output before the step")
    p.add_argument("--u1", type=float, default=3.5, metavar="V", help="output after (default 3.5)")
    p.add_argument("--step-at", type=float, default=10.0, metavar="S", help="step time (10 s)")
    p.add_argument("--duration", type=float, default=300.0, metavar="S", help="run length (300 s)")
    p.add_argument("--seed", type=int, metavar="N", help="sim noise seed")
    p.add_argument("--log", dest="log_out", metavar="PATH", help="log of the --run step test")
    p.add_argument(
        "--final-window",
        type=float,
        default=20.0,
        metavar="S",
        help="y∞ for the two-point method: mean over the last S seconds (default 20)",
    )
    p.add_argument(
        "--smooth",
        type=float,
        default=1.0,
        metavar="S",
        help="two-point: read t28/t63 on an S-second moving average (default 1; 0: raw)",
    )
    p.add_argument(
        "--method",
        choices=("least-squares", "two-point"),
        default="least-squares",
        help="which fit goes into the model file (default least-squares)",
    )
    p.add_argument("-o", "--output", metavar="MODEL.yaml", help="write the model file")
    p.add_argument("--plot", metavar="PNG", help="plot the models against the data")
    p.add_argument("--json", action="store_true", help="print the fits as JSON")
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    import json

    from tankctl.analysis.identify import fit_all, step_response, taylor_reduction
    from tankctl.analysis.model_file import model_file, write_model
    from tankctl.config import LawModel
    from tankctl.core.errors import EXIT_FAULT, TankctlError, UsageError
    from tankctl.log.read import exit_code, read_log
    from tankctl.runtime.steptest import find_output_step, run_step_test

    if bool(args.log) == bool(args.run):
        raise UsageError("give a log with a MANUAL output step, or --run to run a step test")
    for flag, value in (("--at", args.at), ("--final-window", args.final_window),
                        ("--duration", args.duration), ("--smooth", args.smooth)):  # fmt: skip
        if value is not None and (not math.isfinite(value) or value < 0):
            raise UsageError(f"{flag}: expected a finite number >= 0, got {value}")
    for flag, path in (("-o", args.output), ("--plot", args.plot)):
        if path and not Path(path).parent.is_dir():
            raise UsageError(f"{flag} {path}: directory {Path(path).parent} does not exist")
    if args.plot:
        from tankctl.analysis.plot import figure_class

        figure_class()

    if args.run:
        log_path, result = run_step_test(
            rig=args.rig,
            profile=args.profile,
            u0_v=args.u0,
            u1_v=args.u1,
            t_step_s=args.step_at,
            duration_s=args.duration,
            log=args.log_out,
            seed=args.seed,
        )
        if result.exit_code != 0 or result.trips:
            print(f"step test ended: {result.reason} (log {log_path})")
            return max(result.exit_code, EXIT_FAULT)
        print(
            f"step test: {args.u0:g} → {args.u1:g} V at {args.step_at:g} s, log {log_path}",
            file=sys.stderr if args.json else sys.stdout,
        )
        source = str(log_path)
    else:
        log_path, source = Path(args.log), args.log
    data = read_log(log_path, "identify")
    step = find_output_step(data.samples, args.at)
    if step.t_end_s - step.t_step_s < 10.0:
        raise TankctlError(
            f"the output step at {step.t_step_s:g} s lasts only "
            f"{step.t_end_s - step.t_step_s:.1f} s (until {step.ended_by}): too short to fit"
        )
    try:
        fits = fit_all(
            step.t_s,
            step.level_v,
            step.du_v,
            t_step_s=step.t_step_s,
            y0=step.y0_v,
            final_window_s=args.final_window,
            smooth_s=args.smooth,
        )
    except ValueError as exc:
        raise TankctlError(f"{source}: cannot fit the step at {step.t_step_s:g} s: {exc}") from None
    chosen = fits[1] if args.method == "least-squares" else fits[0]

    if args.json:
        doc: dict[str, Any] = {
            "source": source,
            "step": {"t_s": step.t_step_s, "u0_v": step.u0_v, "u1_v": step.u1_v,
                     "y0_v": step.y0_v, "end_s": step.t_end_s, "ended_by": step.ended_by},
            "fits": [{"method": f.method, "gain": f.model.gain, "tau_s": f.model.tau_s,
                      "dead_time_s": f.model.dead_time_s, "rms_v": f.rms_v,
                      "rms_pct_of_change": f.rms_pct_of_change} for f in fits],
        }  # fmt: skip
    else:
        print(
            f"open-loop step {step.u0_v:.3f} → {step.u1_v:.3f} V at {step.t_step_s:g} s "
            f"(MANUAL), {step.t_end_s - step.t_step_s:.1f} s of response until "
            f"{step.ended_by}; level before {step.y0_v:.4f} V"
        )
        print(f"  {'method':<18} {'K (V/V)':>8} {'T (s)':>8} {'t_d (s)':>8} "
              f"{'fit RMS (V)':>12} {'% of change':>11}")  # fmt: skip
        for f in fits:
            m = f.model
            print(f"  {f.method:<18} {m.gain:8.4f} {m.tau_s:8.2f} {m.dead_time_s:8.2f} "
                  f"{f.rms_v:12.5f} {f.rms_pct_of_change:11.3f}")  # fmt: skip
    law: LawModel | None = None
    try:
        law = taylor_reduction(chosen.model)
        law_line = (
            f"law model from {chosen.method} (e^-Ls ≈ 1/(1+Ls)): "
            f"A = {law.a:.5g}, B = {law.b:.5g}, C = {law.c:.5g}"
        )
    except ValueError as exc:
        law_line = f"no law model: {exc}"
        if args.output:
            raise TankctlError(f"cannot write a model file: {exc}") from None
    if args.json:
        doc["law_model"] = None if law is None else {"a": law.a, "b": law.b, "c": law.c}
    else:
        print(f"  {law_line}")

    if args.output:
        name = Path(args.output).stem
        mf = model_file(
            fits,
            chosen,
            name=name,
            description=f"identified by tankctl identify from {Path(source).name}",
            step={"log": source, "t_s": step.t_step_s, "u0_v": step.u0_v, "u1_v": step.u1_v},
        )
        write_model(mf, args.output)
        if not args.json:
            print(f"model written: {args.output}")
    if args.plot:
        from tankctl.analysis.plot import plot_fit

        s = data.samples
        span = step.t_end_s - step.t_step_s
        shown = (s["t_s"] >= step.t_step_s - max(10.0, 0.05 * span)) & (s["t_s"] <= step.t_end_s)
        t_shown = s["t_s"][shown]
        models = [
            (f"{f.method}: K={f.model.gain:.3f} T={f.model.tau_s:.1f} s "
             f"t_d={f.model.dead_time_s:.2f} s",
             step_response(t_shown, f.model, step.du_v, step.y0_v, step.t_step_s))
            for f in fits
        ]  # fmt: skip
        plot_fit(
            t_shown,
            s["level_v"][shown],
            s["u_v"][shown],
            models,
            args.plot,
            title=f"{Path(source).name}: open-loop step",
        )
        if not args.json:
            print(f"plot written: {args.plot}")
    if args.json:
        print(json.dumps(doc, indent=2))
    return exit_code(0, data)
