"""``tankctl tune``: gain search on the batch simulator (CMA-ES), and the gains report."""

from __future__ import annotations

import argparse
from typing import Any

from tankctl.core.names import LAWS


def register(sub: Any) -> None:
    p = sub.add_parser(
        "tune",
        help="search a law's gains on the batch simulator (CMA-ES); --report: gains table",
        description="Search the gains of one law with CMA-ES on the vectorized simulator, "
        "robust over several plants and noise seeds, and write a gain set with its "
        "provenance (usable as tankctl run --gains PATH). With --report, print the "
        "paper-vs-tuned-vs-SMCr-vs-PID table instead.",
    )
    p.add_argument(
        "--controller", choices=LAWS, help="law to tune (default: the run config's, ntsmc)"
    )
    p.add_argument(
        "--profile",
        metavar="NAME|PATH",
        help="profile tuned on (default paper; with a staircase model file in --plants: a "
        "setpoint staircase through its operating points, each step judged against its "
        "local model: docs/commissioning.md)",
    )
    p.add_argument(
        "--staircase",
        metavar="PCT,...",
        help="with a staircase model file: the staircase's levels (%% of span; default the "
        "model's settled levels above 10 %%)",
    )
    p.add_argument(
        "--plants",
        default="eq29,eq31,torricelli",
        metavar="LIST",
        help="plants to be robust over, NAME[:WEIGHT],...: eq29, eq31, torricelli, eq30, eq32, "
        "a model file from tankctl identify -o (its law model goes into the gain set, and "
        "--uncertainty adds plants around it) or profile YAMLs with a plant (default "
        "eq29,eq31,torricelli, equal weights)",
    )
    p.add_argument(
        "--uncertainty",
        metavar="paper|none|K,T,LLO:LHI",
        help="plants added around a model file: the model and corners of K·(1±K), "
        "T·(1±T), L·(1+LLO…1+LHI); default paper = 0.3,0.3,-0.3:1 (±30 %% K and T, dead "
        "time -30 %%…+100 %%), none: the model alone",
    )
    p.add_argument(
        "--from-model",
        metavar="MODEL.yaml",
        help="no search: write gains for every law from the model by formula (SMCr's "
        "published tuning, a lambda-PI, the default NTSMC/TSMC/SMC scaled to the model) "
        "to -o; seconds",
    )
    p.add_argument("--seeds", default="1", metavar="LIST", help="noise seeds (default 1)")
    p.add_argument(
        "--budget",
        type=int,
        metavar="N",
        help="candidate evaluations (default 600; on a staircase 240, in 8 generations of 30)",
    )
    p.add_argument("--seed", type=int, default=1, metavar="S", help="optimizer seed")
    p.add_argument(
        "--popsize",
        type=int,
        metavar="N",
        help="CMA-ES population (default cma's; 20 around a model file)",
    )
    p.add_argument(
        "--gains",
        metavar="NAME|PATH",
        help="start point and the other laws (default tuned; with a model file or "
        "--from-model: the run config's default set, scaled to the model)",
    )
    p.add_argument("--rig", default="sim", metavar="NAME|PATH", help="sim rig (sensor chain)")
    p.add_argument("--period", type=float, default=0.1, metavar="S", help="sample period")
    p.add_argument("-o", "--output", metavar="PATH", help="write the gain set (YAML) here")
    p.add_argument("--force", action="store_true", help="overwrite --output if it exists")
    p.add_argument("--description", metavar="TEXT", help="description of the written gain set")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--report",
        action="store_true",
        help="print the gains comparison table (Markdown; -o writes it to a file)",
    )
    p.add_argument(
        "--write-docs",
        action="store_true",
        help="with --report: rewrite the generated tables of docs/tuning.md (in a clone)",
    )
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    from tankctl.core.errors import UsageError

    if args.report:
        from tankctl.experiments.gains_table import main_report

        return main_report(args)
    if args.from_model:
        from tankctl.batch.commissioning import main_from_model

        return main_from_model(args)
    if not args.controller:
        from tankctl.config import load_run_config

        args.controller = load_run_config(None)[0].controller
    if args.budget is not None and args.budget < 1:
        raise UsageError("--budget: must be at least 1")
    if args.popsize is not None and args.popsize < 2:
        raise UsageError("--popsize: must be at least 2")
    try:
        import cma  # noqa: F401 - the search itself imports it (batch/tune.py)
    except ImportError:
        raise UsageError("tune needs the cma package: pip install 'tankctl[tune]'") from None
    return _run_tune(args)


def _levels(text: str | None) -> list[float] | None:
    from tankctl.core.errors import UsageError

    if not text:
        return None
    try:
        out = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise UsageError(f"--staircase {text}: expected levels in % separated by commas") from None
    if not out or any(not 0.0 < x < 100.0 for x in out):
        raise UsageError(f"--staircase {text}: levels must be between 0 and 100 %")
    return out


def _ints(text: str, flag: str) -> list[int]:
    from tankctl.core.errors import UsageError

    try:
        out = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise UsageError(f"{flag}: expected comma-separated integers, got {text!r}") from None
    if not out or any(x < 0 for x in out):
        raise UsageError(f"{flag}: expected comma-separated integers >= 0, got {text!r}")
    return out


def _run_tune(args: argparse.Namespace) -> int:
    import dataclasses
    import math
    from pathlib import Path

    from tankctl.batch import gainfile
    from tankctl.batch.commissioning import around_models, ramp_of
    from tankctl.batch.plantset import parse_weighted_plants
    from tankctl.batch.stairs import (
        STAIRCASE_BUDGET,
        STAIRCASE_POPSIZE,
        STAIRCASE_SIGMA,
        staircase_profile,
    )
    from tankctl.batch.tune import SIGMA0, Study, Weights, staircase_space, start_values, tune
    from tankctl.config import SimHardware, load_gains, load_profile, load_rig
    from tankctl.core.errors import UsageError
    from tankctl.core.provenance import git_commit

    law = args.controller
    weighted, around = around_models(parse_weighted_plants(args.plants), args)
    plants = [(name, plant) for name, plant, _ in weighted]
    plant_weights = [w for _, _, w in weighted]
    seeds = _ints(args.seeds, "--seeds")
    if not (math.isfinite(args.period) and args.period > 0):
        raise UsageError("--period: expected a positive number")
    out_path = Path(args.output) if args.output else None
    if out_path is not None and out_path.exists() and not args.force:
        raise UsageError(f"-o {out_path}: file exists (add --force to replace it)")
    base = around.base if around is not None else load_gains(args.gains or "tuned")[0]
    staircase = around is not None and bool(around.model.points) and args.profile is None
    if args.staircase and not staircase:
        raise UsageError("--staircase: only with a staircase model file in --plants, no --profile")
    if args.popsize is None and around is not None:
        args.popsize = STAIRCASE_POPSIZE if staircase else around.popsize
    if args.budget is None:
        args.budget = STAIRCASE_BUDGET if staircase else 600
    if getattr(base, law) is None:
        raise UsageError(f"--gains {args.gains}: the gain set has no {law!r} section to start from")
    rig, _ = load_rig(args.rig)
    if not isinstance(rig.hardware, SimHardware):
        raise UsageError(f"--rig {args.rig}: tuning needs a sim rig")
    spec: list[Any] | None = None
    if staircase:
        assert around is not None
        ramp = ramp_of(args, around.model)
        try:
            profile, spec = staircase_profile(around.model, _levels(args.staircase), ramp)
        except ValueError as exc:
            raise UsageError(f"--plants {around.source}: {exc}") from None
    else:
        profile, _ = load_profile(args.profile or "paper")
    if not profile.setpoints or profile.duration_s is None:
        raise UsageError(f"--profile {args.profile}: needs setpoints and a duration")
    weights = Weights()
    study = Study(law, base, plants, seeds, rig, profile, args.period, weights, plant_weights,
                  actuators=around.actuators if around is not None else None,
                  spec=spec, spec_plants=() if around is None or around.spec_plant is None
                  else (around.spec_plant,),
                  extra_space=staircase_space(law, base) if staircase else {})  # fmt: skip
    sigma0 = STAIRCASE_SIGMA if staircase else around.sigma if around is not None else SIGMA0

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    err = Console(stderr=True)
    with Progress(
        TextColumn(f"tune {law}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("best cost {task.fields[best]:.4f}"),
        TimeElapsedColumn(),
        console=err,
        disable=args.no_progress,
        transient=False,
    ) as bar:
        task = bar.add_task("tune", total=args.budget, best=math.inf)

        def progress(done: int, best: float) -> None:
            bar.update(task, completed=done, best=best)

        result = tune(
            study,
            budget=args.budget,
            seed=args.seed,
            popsize=args.popsize,
            sigma0=sigma0,
            progress=progress,
        )

    values = {k: gainfile.round_sig(v) for k, v in result.values.items()}
    tuned = study.gain_set(values)
    paper = load_gains("paper")[0]
    # Around a model the start is the formula path's gains: the fair comparison.
    compare = paper if around is None and getattr(paper, law) is not None else base
    compare_label = "paper" if compare is paper else f"start ({base.name})"
    costs, metrics = study.evaluate([tuned, compare])
    names = [n for n, _ in plants]
    record = {
        "tool": "tankctl tune",
        "tankctl": gainfile.__version__,
        "git_commit": git_commit(),
        "date_utc": gainfile.now_utc(),
        "command": f"tankctl tune --controller {law} "
        + ("" if staircase else f"--profile {args.profile or 'paper'} ")
        + f"--plants {args.plants} --seeds {','.join(map(str, seeds))} "
        f"--budget {args.budget} --seed {args.seed}"
        + (f" --popsize {args.popsize}" if args.popsize else "")
        + (f" --gains {args.gains}" if args.gains not in (None, "tuned") else "")
        + (f" --uncertainty {args.uncertainty}" if args.uncertainty else "")
        + (f" --staircase {args.staircase}" if args.staircase else "")
        + (f" --rig {args.rig}" if args.rig != "sim" else ""),
        "controller": law,
        "profile": profile.name,
        "plants": names,
        "plant_weights": plant_weights,
        "seeds": seeds,
        "rig": rig.name,
        "noise_rms_v": rig.hardware.sensor.noise_rms_v,
        "period_s": args.period,
        "budget": args.budget,
        "seed": args.seed,
        "popsize": args.popsize,
        "sigma0": sigma0,
        "optimizer": "CMA-ES (cma), log10 space, bounds "
        + ", ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in study.space().items()),
        "evaluations": result.evaluations,
        "generations": result.generations,
        "start": {k: gainfile.round_sig(v) for k, v in start_values(study).items()},
        "objective": {
            "formula": "mean over seeds, weighted mean over plants, of IAE_target/iae_ref "
            "+ overshoot*sum(overshoot/overshoot_ref) + settle*sum(settling/settle_ref) "
            "+ load*sum(recovery/load_ref) + tv*TV/tv_ref "
            "+ steady*max(0, steady - limit)/limit + cycle*max(0, cycle - limit)/limit "
            "+ clamp*t_clamp/T + fault*tripped (docs/control.md)",
            "weights": {k: getattr(weights, k) for k in weights.__dataclass_fields__},
            "value": float(costs[0]),
            "start_value": result.start_cost,
            f"{compare_label.split(' ')[0]}_value": float(costs[1]),
        },
        "metrics": _metrics_record(metrics, names, 0),
    }
    if around is not None:
        record["model_file"] = around.source
    if spec is not None and around is not None and around.spec_plant is not None:
        from tankctl.batch.stairs import spec_rows

        rows = spec_rows(metrics, spec, (around.spec_plant, 0))
        record["staircase"] = {
            "judged_on": names[around.spec_plant],
            "steps": [
                {"t_s": r.limit.t_s, "to_pct": round(r.limit.to_pct, 3),
                 "settle_limit_s": round(r.limit.settle_limit_s, 1),
                 "overshoot_pct": round(r.overshoot_pct, 3),
                 "settle_s": None if r.settle_s == float("inf") else round(r.settle_s, 1),
                 "steady_pct": round(r.steady_pct, 3), "cycle_pct": round(r.cycle_pct, 3),
                 "met": r.met}
                for r in rows
            ],
        }  # fmt: skip
    if around is not None:
        record["uncertainty"] = around.uncertainty
        record["start_gains"] = around.start
    name = out_path.stem if out_path else f"tuned-{law}"
    gain_set = gainfile.merged(base, law, values, record, name)
    if args.description:
        gain_set = dataclasses.replace(gain_set, description=args.description)
    header = gainfile.header(gain_set)
    text = gainfile.render(gain_set, header)
    from tankctl.config import GainSet, read_yaml, typedload

    if out_path is not None:
        gainfile.write(out_path, text)
        typedload.load(GainSet, read_yaml(out_path), file=str(out_path))  # it must load back
    _print_comparison(law, study, compare, compare_label, values, metrics, names)
    if spec is not None and around is not None and around.spec_plant is not None:
        from tankctl.batch.stairs import print_spec

        for j, label in ((1, compare_label), (0, "tuned")):
            print_spec(spec, metrics, (around.spec_plant, j), names[around.spec_plant], label)
    if out_path is not None:
        print(f"wrote {out_path} (tankctl run --controller {law} --gains {out_path})")
    else:
        print(text)
    return 0


REPORTED = (
    ("iae_target", "IAE vs target V·s", "{:.1f}"),
    ("ov0_pct", "overshoot 1 %", "{:.1f}"),
    ("ov1_pct", "overshoot 2 %", "{:.1f}"),
    ("worst_settle_s", "worst settling s", "{:.0f}"),
    ("tv_per_s", "TV u V/s", "{:.3f}"),
    ("steady_pct", "steady %", "{:.2f}"),
    ("cycle_pct", "cycle ½pp %", "{:.2f}"),
)


def _metrics_record(metrics: dict[str, Any], names: list[str], j: int) -> dict[str, Any]:
    from tankctl.batch.gainfile import round_sig

    out: dict[str, Any] = {}
    for i, name in enumerate(names):
        row = {}
        for key, values in metrics.items():
            v = float(values[i, j].mean())
            row[key] = None if v != v else round_sig(v)
        out[name] = row
    return out


def _print_comparison(
    law: str,
    study: Any,
    compare: Any,
    compare_label: str,
    values: dict[str, float],
    metrics: dict[str, Any],
    names: list[str],
) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    gains = Table(title=f"{law} gains")
    gains.add_column("parameter")
    gains.add_column(compare_label, justify="right")
    gains.add_column("tuned", justify="right")
    section = compare.for_law(law)
    for key, v in values.items():
        old = (
            compare.derivative_tau_for(law)
            if key == "derivative_tau_s"
            else getattr(section, key, None)
        )
        gains.add_row(key, "published" if old is None else f"{old:.4g}", f"{v:.4g}")
    console.print(gains)
    table = Table(
        title=f"{law} on the {study.profile.name} profile (noise seeds {list(study.seeds)})"
    )
    table.add_column("plant")
    table.add_column("gains")
    for _, label, _ in REPORTED:
        table.add_column(label, justify="right")
    for i, name in enumerate(names):
        for j, label in ((1, compare_label), (0, "tuned")):
            cells = [
                fmt.format(float(metrics[key][i, j].mean())) if key in metrics else "—"
                for key, _, fmt in REPORTED
            ]
            table.add_row(name, label, *cells)
    console.print(table)
