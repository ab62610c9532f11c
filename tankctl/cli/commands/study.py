"""``tankctl study robustness`` (fixed gains over 44 plants, paper protocol) and ``tankctl
study realism`` (the default on √h/FOPDT tanks with dead zone, VFD ramp and noise)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tankctl.core.names import LAWS

DOC = "docs/commissioning.md"
"""The doc quoting the study's tables, one block per command line (in a clone)."""

if TYPE_CHECKING:
    from tankctl.experiments.robustness import Study


def register(sub: Any) -> None:
    p = sub.add_parser(
        "study",
        help="studies on the batch simulator: robustness (44 plants, default gains vs PI), "
        "realism (36 tanks with dead zone, VFD ramp and noise, staircase)",
        description="robustness: the default gain set (the run config's) and two textbook "
        "PI tunings computed from the model (SIMC, lambda = 3 dead times) on 36 FOPDT "
        "plants and 8 sqrt(h) tanks around Eq 29, paper protocol; a table per controller "
        "of limit cycles, overshoot, settling and IAE. realism: the same controllers on sqrt(h) "
        "and FOPDT tanks identified as Eq 29 x pump dead zone x VFD ramp x noise (36 plants), "
        "staircase 25/35/55/70 %; overshoot and settling per step, limit cycle, steady error "
        "(see docs/commissioning.md).",
    )
    p.add_argument("name", choices=("robustness", "realism"), help="which study")
    p.add_argument(
        "--gains", metavar="NAME|PATH", help="gain set (default: the run config's default set)"
    )
    p.add_argument(
        "--laws",
        default="ntsmc",
        metavar="LIST",
        help=f"laws of the gain set to include ({', '.join(LAWS)}; default ntsmc)",
    )
    p.add_argument(
        "--model",
        default="eq29",
        metavar="NAME|PATH",
        help="model file the PI references are computed from (default eq29)",
    )
    p.add_argument(
        "--per-plant",
        action="store_true",
        help="compute every controller from each plant's own model instead (tune "
        "--from-model on every plant: the commissioning path)",
    )
    p.add_argument(
        "--profile",
        metavar="NAME|PATH",
        help="robustness only (default paper; realism runs its staircase)",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="realism only: 4 of the 36 plants (both tanks, no drive and 1 V dead zone with "
        "the 0.25 V/s ramp, 2 mV)",
    )
    p.add_argument("--seed", type=int, default=1, metavar="N", help="noise seed (default 1)")
    p.add_argument("--json", action="store_true", help="print the study as JSON")
    p.add_argument("--out", metavar="DIR", help="write <study>.json and <study>.md here")
    p.add_argument(
        "--write-docs",
        action="store_true",
        help="rewrite this study's table in docs/commissioning.md (in a clone; defaults "
        "but --per-plant and --laws)",
    )
    p.set_defaults(handler=main)


def wide_console() -> Any:
    from rich.console import Console

    console = Console(highlight=False)
    if not console.is_terminal:
        console.width = 160
    return console


def write_study(out: Path, name: str, doc: dict[str, Any], md: str) -> None:
    """``--out DIR``: the study as ``NAME.json`` and ``NAME.md``."""
    import json
    import sys

    (out / f"{name}.json").write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    (out / f"{name}.md").write_text(md, encoding="utf-8")
    print(f"wrote {out}/{name}.json, {name}.md", file=sys.stderr)


def rich_table(title: str, columns: Sequence[str], rows: list[list[str]]) -> Any:
    """A study table: the first column left, the figures right."""
    from rich.table import Table

    table = Table(title=title, title_justify="left")
    for n, col in enumerate(columns):
        table.add_column(col, justify="left" if n == 0 else "right")
    for row in rows:
        table.add_row(*row)
    return table


def main(args: argparse.Namespace) -> int:
    import json
    import sys

    from tankctl.analysis.identify import Fopdt
    from tankctl.analysis.model_file import load_model
    from tankctl.batch.commissioning import default_gains_name
    from tankctl.config import FopdtPlant, load_gains, load_profile, load_rig
    from tankctl.core.errors import LogPathError, UsageError
    from tankctl.experiments.robustness import COLUMNS, NOTES, markdown, run_study, table_rows

    laws = [x.strip() for x in args.laws.split(",") if x.strip()]
    bad = [x for x in laws if x not in LAWS]
    if bad or not laws:
        raise UsageError(f"--laws {args.laws!r}: expected names from {', '.join(LAWS)}")
    if args.write_docs and args.name == "realism":
        raise UsageError("--write-docs: only for study robustness")
    if args.write_docs:
        _check_docs_args(args, laws)
    out = Path(args.out) if args.out else None
    if out is not None:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise LogPathError(f"--out {out}: cannot create ({exc.strerror})") from None
    gains, _ = load_gains(args.gains or default_gains_name())
    missing = [x for x in laws if getattr(gains, x) is None]
    if missing:
        raise UsageError(f"--gains {gains.name}: no {', '.join(missing)} section")
    model_file, _ = load_model(args.model)
    if not isinstance(model_file.plant, FopdtPlant):
        raise UsageError(f"--model {args.model}: needs an FOPDT plant")
    mp = model_file.plant
    model = Fopdt(mp.gain, mp.tau_s, mp.dead_time_s)
    if args.name == "realism":
        if args.profile is not None:
            raise UsageError("--profile: study realism runs its own staircase (25/35/55/70 %)")
        from tankctl.cli.commands.study_realism import run_realism

        return run_realism(args, gains, laws, model, out)
    if args.quick:
        raise UsageError("--quick: only for study realism")
    profile, _ = load_profile(args.profile or "paper")
    if len(profile.setpoints) < 1 or profile.duration_s is None:
        raise UsageError(f"--profile {args.profile}: needs setpoints and a duration")
    rig, _ = load_rig("sim")
    err = sys.stderr

    def progress(label: str) -> None:
        print(f"study robustness: {label} on 44 plants", file=err)

    study = run_study(
        gains,
        rig=rig,
        profile=profile,
        laws=laws,
        model=model,
        per_plant=args.per_plant,
        seed=args.seed,
        progress=progress,
    )
    doc = study.to_dict()
    if args.write_docs:
        print(_write_docs(study, per_plant=args.per_plant, laws=laws), file=err)
    elif args.json:
        print(json.dumps(doc, indent=2))
    else:
        console = wide_console()
        console.print(rich_table(f"robustness over 44 plants — gains {gains.name}", COLUMNS,
                                 table_rows(study)))  # fmt: skip
        console.print(f"[dim]{NOTES}[/]")
    if out is not None:
        write_study(out, "robustness", doc, f"# Robustness study — gains {gains.name}\n\n"
                    + markdown(study))  # fmt: skip
    print(f"{len(study.summaries)} controllers × 44 plants in {study.seconds:.1f} s", file=err)
    return 0


def _check_docs_args(args: argparse.Namespace, laws: list[str]) -> None:
    """The docs quote the study's defaults: refuse any other option with --write-docs, and
    a command line whose table the doc does not have, before the study runs."""
    from tankctl.core.docblock import begin
    from tankctl.core.errors import UsageError
    from tankctl.experiments.robustness import docs_command

    changed = [
        f"--{name.replace('_', '-')}"
        for name, default in (("gains", None), ("model", "eq29"), ("profile", None), ("seed", 1))
        if getattr(args, name) not in (default, "paper" if name == "profile" else default)
    ]
    if changed:
        raise UsageError(f"--write-docs: the docs quote the defaults; drop {', '.join(changed)}")
    command = docs_command(per_plant=args.per_plant, laws=laws)
    if begin(command) not in _doc().read_text(encoding="utf-8"):
        raise UsageError(f"--write-docs: {DOC} has no table of `{command}`")


def _doc() -> Path:
    doc = Path(__file__).resolve().parents[3] / DOC
    if not doc.is_file():
        from tankctl.core.errors import UsageError

        raise UsageError(f"--write-docs needs a clone of the repository ({DOC} not found)")
    return doc


def _write_docs(study: Study, *, per_plant: bool, laws: list[str]) -> str:
    from tankctl.core.docblock import write_block
    from tankctl.experiments.robustness import docs_command, markdown_table

    command = docs_command(per_plant=per_plant, laws=laws)
    changed = write_block(_doc(), command, markdown_table(study))
    return f"{DOC}: {'rewritten' if changed else 'unchanged'}"
