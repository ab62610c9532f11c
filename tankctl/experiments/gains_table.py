"""Paper gains vs tuned gains vs SMCr vs PID on the nominal (Eq 29) and Eq 31 plants.

``build_table()`` returns one row per (plant, gain set, law) with IAE, ISE, settling
time and overshoot of both setpoint steps, total variation of u and time at 5 V,
from the batch simulator (identical to the scalar runtime, tested) on the paper
protocol; ``render_markdown(rows)`` formats them. ``build_predictor_table()`` does
the same with and without the Smith predictor. Both are plain functions so
``tankctl reproduce`` can include them; ``tankctl tune --report`` prints them.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from tankctl.batch.metrics import compute, disturbance_starts
from tankctl.batch.plantset import NAMED_PLANTS
from tankctl.batch.sim import simulate_batch
from tankctl.config import GainSet, PredictorModel, load_gains, load_profile, load_rig

Row = dict[str, Any]

DEFAULT_CASES: tuple[tuple[str, str, str], ...] = (
    ("paper", "ntsmc", "paper NTSMC"),
    ("paper", "tsmc", "paper TSMC"),
    ("paper", "smc", "paper SMC"),
    ("tuned", "ntsmc", "tuned NTSMC"),
    ("tuned", "tsmc", "tuned TSMC"),
    ("tuned", "smc", "tuned SMC"),
    ("tuned-robust", "ntsmc", "robust NTSMC"),
    ("tuned", "smcr", "SMCr"),
    ("tuned", "pid", "PID"),
)
PLANTS = ("eq29", "eq31")


def _rows_for(
    label: str,
    gains: GainSet,
    law: str,
    plants: Sequence[str],
    *,
    profile_name: str,
    seed: int,
    predictor: PredictorModel | None = None,
) -> list[Row]:
    rig = load_rig("sim")[0]
    profile = load_profile(profile_name)[0]
    res = simulate_batch(
        law,
        [gains],
        [NAMED_PLANTS[p][0] for p in plants],
        [seed],
        rig=rig,
        profile=profile,
        predictor=predictor,
    )
    m = compute(res, disturbance_starts_s=disturbance_starts(profile))
    rows = []
    for i, plant in enumerate(plants):
        row: Row = {"plant": plant, "gains": label, "law": law, "gain_set": gains.name}
        if predictor is not None:
            row["predictor"] = "smith"
        for key in (
            "iae",
            "ise",
            "ts0_s",
            "ov0_pct",
            "ts1_s",
            "ov1_pct",
            "dev0_pct",
            "steady_dev_pct",
            "tv_per_s",
            "at_max_s",
        ):
            value = float(m[key][i]) if key in m else float("nan")
            row[key] = None if value != value else value
        rows.append(row)
    return rows


def build_table(
    cases: Sequence[tuple[str, str, str]] = DEFAULT_CASES,
    plants: Sequence[str] = PLANTS,
    *,
    profile: str = "paper",
    seed: int = 1,
) -> list[Row]:
    """One row per plant × (gain set, law); gain sets are names in config/gains."""
    rows: list[Row] = []
    for gains_name, law, label in cases:
        gains = load_gains(gains_name)[0]
        if getattr(gains, law) is None:
            continue
        rows += _rows_for(label, gains, law, plants, profile_name=profile, seed=seed)
    rows.sort(key=lambda r: plants.index(r["plant"]))
    return rows


def build_predictor_table(
    cases: Sequence[tuple[str, str, str]] = DEFAULT_CASES,
    plants: Sequence[str] = PLANTS,
    *,
    profile: str = "paper",
    seed: int = 1,
) -> list[Row]:
    """As build_table, each case without and with a Smith predictor whose model is
    the identified Eq 29 (so on Eq 31 the model is mismatched)."""
    model = PredictorModel(gain=0.64, tau_s=35.0, dead_time_s=4.0)
    rows: list[Row] = []
    for gains_name, law, label in cases:
        gains = load_gains(gains_name)[0]
        if getattr(gains, law) is None:
            continue
        for pred in (None, model):
            rows += _rows_for(
                label, gains, law, plants, profile_name=profile, seed=seed, predictor=pred
            )
    rows.sort(key=lambda r: plants.index(r["plant"]))
    return rows


COLUMNS = (
    ("iae", "IAE V·s", "{:.1f}"),
    ("ise", "ISE V²·s", "{:.1f}"),
    ("ts0_s", "Ts 0→40 s", "{:.0f}"),
    ("ov0_pct", "Ov 0→40 %", "{:.1f}"),
    ("ts1_s", "Ts 40→50 s", "{:.0f}"),
    ("ov1_pct", "Ov 40→50 %", "{:.1f}"),
    ("steady_dev_pct", "steady dev %", "{:.2f}"),
    ("tv_per_s", "TV u V/s", "{:.3f}"),
    ("at_max_s", "at 5 V s", "{:.0f}"),
)


def render_markdown(rows: Sequence[Row]) -> str:
    """A Markdown table; '—' where a step never settled (±2 % band) before the next event."""
    pred = any("predictor" in r for r in rows)
    head = ["plant", "gains", *(["predictor"] if pred else []), *(c[1] for c in COLUMNS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["plant"], r["gains"]]
        if pred:
            cells.append(r.get("predictor", "none"))
        for key, _, fmt in COLUMNS:
            v = r.get(key)
            cells.append("—" if v is None else fmt.format(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


NOTES = (
    "Paper protocol (0→40 % at 0 s, 40→50 % at 600 s, +1.2 % level for 10 s at 800 s, "
    "1000 s), virtual tank with 2 mV rms noise and the 12-bit ADC, 100 ms, derivative filter "
    "τ = 1 s. IAE/ISE on the measured level (V, s); Ts into ±2 % of the step size, from the "
    "level at the step, '—' = not settled before the next event; Ov in % of the step; steady "
    "dev = largest |e| in the last 100 s before each event, % of span; TV = total variation "
    "of u per second; at 5 V = total time at the upper clamp. eq29 = 0.64 e^-4s/(35s+1), "
    "eq31 = 0.832 e^-2.8s/(45.5s+1)."
)


DOCS_COMMAND = "tankctl tune --report --write-docs"
DOC = "docs/tuning.md"
"""The doc holding both tables, in the block generated by DOCS_COMMAND (in a clone)."""


def docs_text() -> str:
    """Both tables and their notes as docs/tuning.md quotes them."""
    return (
        render_markdown(build_table())
        + "\n"
        + NOTES
        + "\n\nSmith predictor (`--predictor smith`, model Eq 29; on eq31 the model is "
        + "mismatched):\n\n"
        + render_markdown(build_predictor_table())
    )


def main_report(args: argparse.Namespace) -> int:
    from pathlib import Path

    if getattr(args, "write_docs", False):
        from tankctl.core.docblock import write_block
        from tankctl.core.errors import UsageError

        doc = Path(__file__).resolve().parents[2] / DOC
        if not doc.is_file():
            raise UsageError(f"--write-docs needs a clone of the repository ({DOC} not found)")
        changed = write_block(doc, DOCS_COMMAND, docs_text())
        print(f"{DOC}: {'rewritten' if changed else 'unchanged'}")
        return 0
    text = "### Gains comparison\n\n" + render_markdown(build_table()) + "\n" + NOTES + "\n"
    text += (
        "\n### Smith predictor (model: Eq 29)\n\n" + render_markdown(build_predictor_table()) + "\n"
    )
    if getattr(args, "output", None):
        Path(args.output).write_text(text, encoding="utf-8")
        print(f"wrote {args.output}")
    else:
        print(text, end="")
    return 0
