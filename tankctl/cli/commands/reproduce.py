"""``tankctl reproduce``: the paper's Tables 2–4 and robustness study, beside the paper's."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "reproduce",
        help="the paper's Tables 2-4 (and the Eq 31 robustness study) beside the paper's",
        description="Run SMC, TSMC and NTSMC (the paper's Table 1 gains and the tuned ones) "
        "and PID (tuned), with SIMC and lambda PI references computed from the Eq 29 model, "
        "on the paper protocol, on the nominal (Eq 29) and robust (Eq 31) "
        "virtual tank, lock-step; print Tables 2, 3 and 4 with the paper's numbers. With "
        "--out DIR also write report.md, metrics.json and figures (if matplotlib is "
        "installed).",
    )
    p.add_argument("--out", metavar="DIR", help="write report.md, metrics.json and figures here")
    p.add_argument("--seed", type=int, metavar="N", help="sim noise seed (default: rig file)")
    p.add_argument("--no-figures", action="store_true", help="do not write figures")
    p.add_argument("--json", action="store_true", help="print the tables as JSON")
    p.add_argument(
        "--write-docs",
        action="store_true",
        help="rewrite the generated tables of docs/experiments.md (in a clone; rig-file seed)",
    )
    p.add_argument(
        "--jobs",
        type=int,
        metavar="N",
        help="processes for the runs and figures (default: 2, or 1 on a 1-CPU machine)",
    )
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    import time

    from tankctl.analysis.render import print_table
    from tankctl.batch.parallel import default_jobs
    from tankctl.core.errors import LogPathError, UsageError
    from tankctl.experiments.report import tables_json, write_docs, write_figures, write_report
    from tankctl.experiments.reproduce import reproduce

    start = time.perf_counter()
    jobs = default_jobs() if args.jobs is None else args.jobs
    if jobs < 1:
        raise UsageError(f"--jobs {jobs}: expected a number of processes >= 1")
    if args.write_docs and args.seed is not None:
        raise UsageError("--write-docs: the docs quote the rig file's seed; drop --seed")
    out = Path(args.out) if args.out else None
    if out is not None:
        if out.exists() and not out.is_dir():
            raise LogPathError(f"--out {out}: exists and is not a directory")
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise LogPathError(f"--out {out}: cannot create ({exc.strerror})") from None
    repro = reproduce(seed=args.seed, jobs=jobs)
    if args.write_docs:
        print(write_docs(repro))
    elif args.json:
        print(tables_json(repro))
    else:
        for table in repro.tables:
            print_table(table)
            print()
    if out is not None:
        figures: list[Path] = []
        note = "Figures not written (--no-figures)."
        if not args.no_figures:
            from tankctl.analysis.plot import INSTALL_HINT, have_matplotlib

            if have_matplotlib():
                figures = write_figures(repro, out, jobs=jobs)
            else:
                note = f"No figures: {INSTALL_HINT}."
                print(f"tankctl reproduce: {INSTALL_HINT}; no figures written", file=sys.stderr)
        command = "tankctl reproduce --out " + str(out)
        report = write_report(repro, out, figures=figures, command=command, figures_note=note)
        written = ", ".join(p.name for p in [report, *figures])
        print(f"wrote {out}: {written}, metrics.json", file=sys.stderr if args.json else sys.stdout)
    elapsed = time.perf_counter() - start
    print(
        f"{len(repro.runs)} lock-step runs of 1000 s in {repro.seconds:.1f} s "
        f"({jobs} process{'es' if jobs > 1 else ''}); total {elapsed:.1f} s",
        file=sys.stderr if args.json else sys.stdout,
    )
    return 0
