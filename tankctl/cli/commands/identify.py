"""``tankctl identify``: FOPDT from an open-loop step, two-point (Eq 28) and least squares."""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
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
    p.add_argument(
        "--single-step",
        action="store_true",
        help="with --run: one step --u0 → --u1 instead of the staircase",
    )
    p.add_argument(
        "--staircase",
        action="store_true",
        help="with a log: fit every MANUAL output step of it as a staircase",
    )
    p.add_argument(
        "--levels",
        metavar="V,V,...",
        help="the staircase's output levels (default 40,55,75,90,65 %% of the output range)",
    )
    p.add_argument(
        "--min-hold", type=float, default=60.0, metavar="S", help="staircase: hold ≥ S (60)"
    )
    p.add_argument(
        "--max-hold",
        type=float,
        default=400.0,
        metavar="S",
        help="staircase: a step not settled after S seconds ends anyway (400)",
    )
    p.add_argument("--at", type=float, metavar="S", help="use the first output step at/after S")
    p.add_argument(
        "--run",
        action="store_true",
        help="run the test instead of reading a log (a staircase unless --single-step)",
    )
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


@dataclass
class Identified:
    """What identify found, before it is rendered: the step, the fits, the law model."""

    source: str
    data: Any
    """The log read (``tankctl.log.read.RunData``)."""
    step: Any
    """The output step (``tankctl.runtime.steptest.OutputStep``)."""
    fits: list[Any]
    chosen: Any
    law: Any
    """The law model (``LawModel``) from the chosen fit, or None (``law_error`` says why)."""
    law_error: str = ""


def main(args: argparse.Namespace) -> int:
    from tankctl.core.errors import TankctlError
    from tankctl.log.read import exit_code

    _check(args)
    if (args.run and not args.single_step) or (args.log and args.staircase):
        from tankctl.cli.commands.identify_staircase import staircase_main

        return staircase_main(args)
    found = _identify(args)
    if isinstance(found, int):
        return found  # the step test did not finish
    if args.output and found.law is None:
        raise TankctlError(f"cannot write a model file: {found.law_error}")
    written = _write_outputs(args, found)
    print(render_json(found) if args.json else render_text(found, written))
    return exit_code(0, found.data)


def _check(args: argparse.Namespace) -> None:
    from tankctl.core.errors import UsageError

    if bool(args.log) == bool(args.run):
        raise UsageError("give a log with a MANUAL output step, or --run to run a step test")
    if args.single_step and not args.run:
        raise UsageError("--single-step goes with --run (a log's single step is the default)")
    if args.staircase and args.run:
        raise UsageError("--staircase reads a log; --run runs a staircase by default")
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


def _identify(args: argparse.Namespace) -> Identified | int:
    """The step (from the log, or a step test run now), its fits and the law model."""
    from tankctl.analysis.identify import fit_all, taylor_reduction
    from tankctl.core.errors import EXIT_FAULT, TankctlError
    from tankctl.log.read import read_log
    from tankctl.runtime.steptest import find_output_step, run_step_test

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
    found = Identified(source, data, step, fits, chosen, None)
    try:
        found.law = taylor_reduction(chosen.model)
    except ValueError as exc:
        found.law_error = str(exc)
    return found


def render_json(found: Identified) -> str:
    import json

    step, law = found.step, found.law
    doc: dict[str, Any] = {
        "source": found.source,
        "step": {"t_s": step.t_step_s, "u0_v": step.u0_v, "u1_v": step.u1_v,
                 "y0_v": step.y0_v, "end_s": step.t_end_s, "ended_by": step.ended_by},
        "fits": [{"method": f.method, "gain": f.model.gain, "tau_s": f.model.tau_s,
                  "dead_time_s": f.model.dead_time_s, "rms_v": f.rms_v,
                  "rms_pct_of_change": f.rms_pct_of_change} for f in found.fits],
        "law_model": None if law is None else {"a": law.a, "b": law.b, "c": law.c},
    }  # fmt: skip
    return json.dumps(doc, indent=2)


def render_text(found: Identified, written: list[str]) -> str:
    step, law, chosen = found.step, found.law, found.chosen
    lines = [
        f"open-loop step {step.u0_v:.3f} → {step.u1_v:.3f} V at {step.t_step_s:g} s "
        f"(MANUAL), {step.t_end_s - step.t_step_s:.1f} s of response until "
        f"{step.ended_by}; level before {step.y0_v:.4f} V",
        f"  {'method':<18} {'K (V/V)':>8} {'T (s)':>8} {'t_d (s)':>8} "
        f"{'fit RMS (V)':>12} {'% of change':>11}",
    ]
    for f in found.fits:
        m = f.model
        lines.append(f"  {f.method:<18} {m.gain:8.4f} {m.tau_s:8.2f} {m.dead_time_s:8.2f} "
                     f"{f.rms_v:12.5f} {f.rms_pct_of_change:11.3f}")  # fmt: skip
    if law is None:
        lines.append(f"  no law model: {found.law_error}")
    else:
        lines.append(
            f"  law model from {chosen.method} (e^-Ls ≈ 1/(1+Ls)): "
            f"A = {law.a:.5g}, B = {law.b:.5g}, C = {law.c:.5g}"
        )
    return "\n".join([*lines, *written])


def _write_outputs(args: argparse.Namespace, found: Identified) -> list[str]:
    """The model file (-o) and the plot (--plot); the lines that say so."""
    from tankctl.analysis.identify import step_response
    from tankctl.analysis.model_file import model_file, write_model

    written = []
    step, source, fits = found.step, found.source, found.fits
    if args.output:
        mf = model_file(
            fits,
            found.chosen,
            name=Path(args.output).stem,
            description=f"identified by tankctl identify from {Path(source).name}",
            step={"log": source, "t_s": step.t_step_s, "u0_v": step.u0_v, "u1_v": step.u1_v},
        )
        write_model(mf, args.output)
        written.append(f"model written: {args.output}")
    if args.plot:
        from tankctl.analysis.plot import plot_fit

        s = found.data.samples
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
        written.append(f"plot written: {args.plot}")
    return written
