"""``tankctl study realism``: its run and output (the arguments are ``study``'s)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from tankctl.analysis.identify import Fopdt
from tankctl.cli.commands.study import rich_table, wide_console, write_study
from tankctl.config import GainSet, load_rig


def run_realism(
    args: argparse.Namespace, gains: GainSet, laws: list[str], model: Fopdt, out: Path | None
) -> int:
    from tankctl.experiments.realism import (
        NOTES,
        PLANT_COLUMNS,
        SUMMARY_COLUMNS,
        markdown,
        plant_rows,
        run_study,
        summary_rows,
    )

    err = sys.stderr
    rig, _ = load_rig("sim")

    def progress(label: str) -> None:
        print(f"study realism: {label}", file=err)

    study = run_study(gains, rig=rig, laws=laws, model=model, per_plant=args.per_plant,
                      quick=args.quick, seed=args.seed, progress=progress)  # fmt: skip
    n = study.setup["plants"]
    doc = study.to_dict()
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        console = wide_console()
        for s in study.summaries:
            console.print(rich_table(f"realism — {s.label}", PLANT_COLUMNS, plant_rows(s)))
        console.print(rich_table(f"realism over {n} plants — gains {gains.name}",
                                 SUMMARY_COLUMNS, summary_rows(study)))  # fmt: skip
        console.print(f"[dim]{NOTES}[/]")
    if out is not None:
        write_study(out, "realism", doc, f"# Realism study — gains {gains.name}\n\n"
                    + markdown(study))  # fmt: skip
    print(f"{len(study.summaries)} controllers × {n} plants in {study.seconds:.1f} s", file=err)
    return 0
