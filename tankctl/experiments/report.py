"""The files ``tankctl reproduce --out DIR`` writes: figures, metrics.json, report.md."""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path
from typing import TYPE_CHECKING

from tankctl.analysis.figure import FigureRun
from tankctl.analysis.render import markdown_table
from tankctl.analysis.steps import to_json
from tankctl.analysis.tables import PLANTS

if TYPE_CHECKING:
    from tankctl.experiments.reproduce import Reproduction

DIFFERENCES = """\
## Why our numbers differ from the paper's

- **Model vs rig.** The paper's tables come from its rig and Simulink; ours from the
  virtual tank running Eq 29 exactly (linear FOPDT, 4 s dead time as a delay line) with a
  simulated transmitter (noise, 12-bit ADC). The real tank drains through a valve
  (√h outflow): its gain and time constant change with level, which no FOPDT has.
- **The paper's gains do not regulate Eq 29.** With Table 1 gains the laws divide by
  C ≈ 0.005, an amplification of ≈ 200: the switching term alone is worth hundreds of
  volts, so u goes rail to rail, and with a 4 s dead time every law settles into a limit
  cycle of about ±4–5 % level. Hence "not settled", ±2.5 V amplitude (0–5 V), large IAE.
  The tuned sets (`config/gains/tuned.yaml`) are found on the same simulator and do
  regulate; the paper's own Fig 4–12 traces cannot be reproduced with its gains on its
  model.
- **Sample period and derivative.** We sample at 0.1 s and take θ̇ from a first-order
  filtered difference (τ = 1 s, docs/laws.md). The paper gives neither its Simulink step nor
  how θ̇ was obtained; both change the laws' behaviour near the switching surface.
- **Law model.** The paper's gains run with its Eq 30 (A, B, C), which is not the
  reduction of Eq 29 (docs/laws.md); the tuned sets use the consistent reduction. On the
  Eq 31 plant the laws keep their nominal model: that is what a robustness test is.
- **Units of the error indices.** The paper gives none; volts (0–5 V span) and seconds
  fit (docs/laws.md). Its ISE for NTSMC (49.93) and TSMC (52.12) are below the ~53.8 V²·s
  that any 0–5 V input can reach on Eq 29, and its MSE is not ISE over a fixed time.
- **Disturbance.** The virtual tank adds the +1.2 % to the measured level for 10 s; the
  paper does not say how its disturbance entered the process.
- **Metric definitions.** Ours are stated with each table (band, window, smoothing);
  the paper's are not (for instance, whether Ts is measured from 0 or from the step,
  and over which window the chattering amplitude is read).
"""


def _figure(job: tuple[Path, FigureRun]) -> Path:
    from tankctl.analysis.plot import plot_runs

    path, run = job
    return plot_runs([run], path)


def write_figures(repro: Reproduction, out_dir: Path, *, jobs: int = 1) -> list[Path]:
    """One figure per law, gain set and plant, in the paper's per-law layout (its Figs
    4–12): overlaid laws with rail-to-rail outputs would hide each other."""
    from tankctl.batch.parallel import map_jobs

    jobs_: list[tuple[Path, FigureRun]] = []
    order = {key: i for i, key in enumerate(PLANTS)}
    for r in sorted(repro.runs, key=lambda r: (order[r.case.plant], r.case.gains, r.case.law)):
        plant = PLANTS[r.case.plant]
        run = FigureRun(
            samples=r.samples,
            law=r.case.law,
            gains=r.case.gains,
            plant=f"{plant.label} {r.plant}".strip(),
            source=f"tankctl reproduce, profile {plant.profile}, lock-step",
            steps=r.steps,
            disturbances=r.disturbances,
            limits_v=r.limits_v,
        )
        jobs_.append((out_dir / f"{plant.key}-{r.case.gains}-{r.case.law}.png", run))
    return map_jobs(_figure, jobs_, jobs)


def write_report(
    repro: Reproduction,
    out_dir: Path,
    *,
    figures: list[Path],
    command: str,
    figures_note: str = "",
) -> Path:
    from tankctl.core.provenance import __version__, git_commit

    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(
        to_json([r.metrics for r in repro.runs]) + "\n", encoding="utf-8"
    )
    now = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    commit = git_commit()
    lines = [
        "# Reproduction of Laware et al. 2023, Tables 2–4",
        "",
        f"`{command}` — tankctl {__version__}"
        + (f" ({commit[:10]})" if commit else "")
        + f", {now}; {len(repro.runs)} lock-step runs in {repro.seconds:.1f} s.",
        "",
        "Setup: " + "; ".join(f"{k}: {v}" for k, v in repro.setup.items()) + ".",
        "",
        f"Metric definitions: {repro.options.describe()}. The paper's numbers are in "
        "italics; they are references, not targets (docs/experiments.md).",
        "",
    ]
    for table in repro.tables:
        lines += [markdown_table(table), ""]
    lines += ["## Figures", ""]
    if figures:
        lines += [f"![{p.stem}]({p.name})" for p in figures]
    else:
        lines.append(figures_note or "No figures written.")
    lines += ["", DIFFERENCES, "## Runs", ""]
    lines += ["| run | wall time (s) |", "|---|---:|"]
    lines += [f"| {r.case.label} | {r.seconds:.2f} |" for r in repro.runs]
    lines += ["", "All metrics of every run: `metrics.json`."]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


DOCS_COMMAND = "tankctl reproduce --write-docs"
DOC = "docs/experiments.md"
"""The doc quoting every table, in the block generated by DOCS_COMMAND (in a clone)."""


def docs_text(repro: Reproduction) -> str:
    """Every table with its notes, as docs/experiments.md quotes them (rig-file seed)."""
    return "\n".join(markdown_table(table) for table in repro.tables)


def write_docs(repro: Reproduction) -> str:
    """Rewrite the block of DOCS_COMMAND in the clone's DOC; one line saying what happened."""
    from tankctl.core.docblock import write_block
    from tankctl.core.errors import UsageError

    doc = Path(__file__).resolve().parents[2] / DOC
    if not doc.is_file():
        raise UsageError(f"--write-docs needs a clone of the repository ({DOC} not found)")
    changed = write_block(doc, DOCS_COMMAND, docs_text(repro))
    return f"{DOC}: {'rewritten' if changed else 'unchanged'}"


def tables_json(repro: Reproduction) -> str:
    return json.dumps(
        [
            {"title": t.title, "columns": t.columns, "rows": t.rows,
             "reference_rows": sorted(t.reference_rows), "notes": t.notes}
            for t in repro.tables
        ],
        indent=2,
    )  # fmt: skip
