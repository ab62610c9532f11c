"""The paper's Tables 2–4 beside ours, as a list of table builders.

A ``TableSpec`` names the runs (``Case``: law × gain set × plant) it needs and a
builder that turns their metrics into ``Table`` objects; ``tankctl reproduce``
runs the union of the cases of ``TABLES`` and prints every table. Adding a
table is appending a ``TableSpec`` (with any new cases) to ``TABLES``.

The paper's numbers are references printed beside ours, not targets (docs/experiments.md).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from tankctl.analysis.steps import RunMetrics


@dataclass(frozen=True)
class Plant:
    key: str
    profile: str
    """The experiment profile that runs the protocol on this plant."""
    label: str


PLANTS = {
    "nominal": Plant("nominal", "paper", "Eq 29"),
    "robust": Plant("robust", "paper-robust", "Eq 31"),
}


@dataclass(frozen=True, order=True)
class Case:
    law: str
    gains: str
    plant: str
    """A key of PLANTS."""

    @property
    def label(self) -> str:
        return f"{self.law}-{self.gains}-{self.plant}"


Results = Mapping[Case, RunMetrics]


@dataclass
class Table:
    title: str
    columns: list[str]
    rows: list[list[str]] = field(default_factory=list)
    reference_rows: set[int] = field(default_factory=set)
    """Indexes of rows that hold the paper's numbers (shown dimmed / in italics)."""
    notes: list[str] = field(default_factory=list)

    def add(self, row: list[str], *, reference: bool = False) -> None:
        if reference:
            self.reference_rows.add(len(self.rows))
        self.rows.append(row)


@dataclass(frozen=True)
class TableSpec:
    name: str
    cases: tuple[Case, ...]
    build: Callable[[Results], list[Table]]


# --- the paper's numbers (Laware et al. 2023) --------------------------------------------------

PAPER: dict[str, dict[str, str]] = {
    "ntsmc": {"Ts": "59.8", "Tr": "29.2", "Ov": "0", "Dev": "1.04", "IAE": "79.92",
              "ISE": "49.93", "MSE": "0.2501", "amp": "±1.064", "init": "25.8"},
    "tsmc": {"Ts": "62.2", "Tr": "32.4", "Ov": "0.65", "Dev": "2.15", "IAE": "82.52",
             "ISE": "52.12", "MSE": "0.301", "amp": "±1.734", "init": "38.4"},
    "smc": {"Ts": "64.4", "Tr": "35.5", "Ov": "0.45", "Dev": "2.65", "IAE": "84.25",
            "ISE": "54.07", "MSE": "0.437", "amp": "+5", "init": "oscillates 0–5 V"},
}  # fmt: skip
PAPER_SOURCE = "Laware 2023"

LAW_NAMES = {"ntsmc": "NTSMC", "tsmc": "TSMC", "smc": "SMC", "pid": "PID", "smcr": "SMCr"}
SMC_LAWS = ("ntsmc", "tsmc", "smc")
GAIN_SETS = ("paper", "tuned")
SHIPPED = "default"
"""The gain set ``tankctl run`` uses (config/run.yaml ``gains:``): its NTSMC is the law
tankctl ships as its answer, shown beside the paper's and the tuned sets."""


def gain_sets(law: str) -> tuple[str, ...]:
    """The gain sets a law's rows show in Tables 2–4."""
    return (*GAIN_SETS, SHIPPED) if law == "ntsmc" else GAIN_SETS


def paper_cases() -> tuple[Case, ...]:
    """What the paper ran (Table 1 gains) and the tuned sets, the shipped default NTSMC,
    plus PID (tuned only: the paper has no PID), on both plants."""
    cases = [Case(law, g, p) for p in PLANTS for law in SMC_LAWS for g in gain_sets(law)]
    cases += [Case("pid", "tuned", p) for p in PLANTS]
    return tuple(cases)


# --- cell formatting -------------------------------------------------------------------------


def num(x: float | None, digits: int = 2, missing: str = "—") -> str:
    return missing if x is None else f"{x:.{digits}f}"


Column = tuple[str, str, Callable[[RunMetrics], str]]
"""(header, key in PAPER, cell of our metrics)."""


def _metric_tables(
    title: str, columns: Sequence[Column], results: Results, notes: list[str]
) -> list[Table]:
    tables = []
    for plant in PLANTS.values():
        table = Table(
            title=f"{title} — {plant.label} plant ({plant.key})",
            columns=["controller", "gains", *(c[0] for c in columns)],
            notes=list(notes),
        )
        for law in ("ntsmc", "tsmc", "smc", "pid"):
            if plant.key == "nominal" and law in PAPER:
                paper = PAPER[law]
                cells = [paper.get(key, "—") for _, key, _ in columns]
                table.add([LAW_NAMES[law], PAPER_SOURCE, *cells], reference=True)
            for gains in gain_sets(law):
                metrics = results.get(Case(law, gains, plant.key))
                if metrics is not None:
                    cells = [cell(metrics) for _, _, cell in columns]
                    table.add([LAW_NAMES[law], gains, *cells])
        if plant.key == "robust":
            table.notes.append("The paper gives no table for the Eq 31 plant (figures only).")
        tables.append(table)
    return tables


def _step1(m: RunMetrics) -> str:
    s = m.step(0)
    return "—" if s is None else num(s.settling_time_s, 1, "not settled")


def _rise1(m: RunMetrics) -> str:
    s = m.step(0)
    return "—" if s is None else num(s.rise_time_s, 1, "not reached")


def _overshoot1(m: RunMetrics) -> str:
    s = m.step(0)
    return "—" if s is None else num(s.overshoot_pct, 2)


def _deviation(m: RunMetrics) -> str:
    d = m.disturbance(0)
    return "—" if d is None else f"{d.peak_deviation_pct:+.2f}"


def _any(results: Results) -> RunMetrics | None:
    return next(iter(results.values()), None)


def table2(results: Results) -> list[Table]:
    m = _any(results)
    band = f"±{m.options.band_frac * 100:g} %" if m else "±2 %"
    hold = f"{m.options.hold_s:g} s" if m else "30 s"
    return _metric_tables(
        "Table 2: time-domain specifications",
        [
            ("Ts (s)", "Ts", _step1),
            ("Tr (s)", "Tr", _rise1),
            ("Ov (%)", "Ov", _overshoot1),
            ("%Dev", "Dev", _deviation),
        ],
        results,
        [
            "Ts, Tr, Ov: the 0 → 40 % step, measured from the level at the step; Ts into "
            f"{band} of the step size, held ≥ {hold} before the 40 → 50 % step; Tr 10 → 90 %; "
            "Ov in % of the step.",
            "%Dev: peak level − setpoint (% of span) after the +1.2 % disturbance at 800 s.",
        ],
    )


def table3(results: Results) -> list[Table]:
    return _metric_tables(
        "Table 3: error indices",
        [
            ("IAE (V·s)", "IAE", lambda m: num(m.errors.iae_v_s, 2)),
            ("ISE (V²·s)", "ISE", lambda m: num(m.errors.ise_v2_s, 2)),
            ("MSE (V²)", "MSE", lambda m: num(m.errors.mse_v2, 4)),
        ],
        results,
        [
            "Over the whole 1000 s run, e = target − θ in volts of the 0–5 V span; the paper gives "
            "no units (docs/laws.md: volts and seconds fit). Its ISE for NTSMC and TSMC are below "
            "the ~53.8 V²·s any 0–5 V input can reach on Eq 29, and its MSE is not ISE/1000 s."
        ],
    )


def _amplitude(m: RunMetrics) -> str:
    c = m.chattering
    return "—" if c.amplitude_v is None else f"±{c.amplitude_v:.3f}"


def _initial(m: RunMetrics) -> str:
    return num(m.chattering.initial_at_max_s, 1, "never at 5 V")


def table4(results: Results) -> list[Table]:
    m = _any(results)
    window = (
        f"{m.chattering.window_start_s:g}–{m.chattering.window_end_s:g} s" if m else "500–600 s"
    )
    return _metric_tables(
        "Table 4: chattering",
        [
            ("amplitude (V)", "amp", _amplitude),
            ("about (V)", "", lambda m: num(m.chattering.centre_v, 2)),
            ("initial at 5 V (s)", "init", _initial),
            ("TV of u (V/s)", "", lambda m: num(m.chattering.tv_v_per_s, 2)),
        ],
        results,
        [
            f"Amplitude: half peak-to-peak of u over {window} (steady state at 40 %), about "
            "the middle of its swing; initial: the first stretch at 5 V; TV: total variation "
            "of u per second over the run (not in the paper).",
        ],
    )


# --- beyond the paper: gains that work on the dead time (issue 8) -------------------------------

GAINS_CASES: tuple[tuple[str, str], ...] = (
    ("ntsmc", "paper"),
    ("tsmc", "paper"),
    ("smc", "paper"),
    ("ntsmc", "tuned"),
    ("ntsmc", SHIPPED),
    ("tsmc", "tuned"),
    ("smc", "tuned"),
    ("ntsmc", "tuned-robust"),
    ("smcr", "tuned"),
    ("pid", "tuned"),
    ("pid", "simc-pi"),
    ("pid", "lambda-pi"),
)

REFERENCE_PI = {"simc-pi": "SIMC PI", "lambda-pi": "λ-PI"}
"""Textbook PI tunings tankctl computes from the nominal model (Eq 29), not gain-set
files: SIMC (τc = θ) and λ-tuning (λ = 3θ), ``tankctl.analysis.model_gains``."""


def _settle(n: int) -> Callable[[RunMetrics], str]:
    def cell(m: RunMetrics) -> str:
        s = m.step(n)
        return "—" if s is None else num(s.settling_time_s, 0, "not settled")

    return cell


def _over(n: int) -> Callable[[RunMetrics], str]:
    def cell(m: RunMetrics) -> str:
        s = m.step(n)
        return "—" if s is None else num(s.overshoot_pct, 1)

    return cell


def gains_table(results: Results) -> list[Table]:
    """Paper gains vs tuned gains vs SMCr vs PID, nominal and Eq 31 plants."""
    columns: list[tuple[str, Callable[[RunMetrics], str]]] = [
        ("IAE (V·s)", lambda m: num(m.errors.iae_v_s, 1)),
        ("ISE (V²·s)", lambda m: num(m.errors.ise_v2_s, 1)),
        ("Ts 0→40 (s)", _settle(0)),
        ("Ov 0→40 (%)", _over(0)),
        ("Ts 40→50 (s)", _settle(1)),
        ("Ov 40→50 (%)", _over(1)),
        ("TV of u (V/s)", lambda m: num(m.chattering.tv_v_per_s, 3)),
        ("at 5 V (s)", lambda m: num(m.chattering.at_max_s, 0)),
    ]
    tables = []
    for plant in PLANTS.values():
        table = Table(
            title=f"Gains that regulate the dead time — {plant.label} plant ({plant.key})",
            columns=["controller", "gains", *(c[0] for c in columns)],
            notes=[
                "Not in the paper. paper: Table 1 gains; tuned: `tankctl tune` on Eq 29 + Eq 31; "
                "default: the shipped set (config/run.yaml), NTSMC behind a reference model of "
                "Eq 29 (docs/control.md); tuned-robust: also the nonlinear √h tank; SMCr: "
                "Camacho & Smith's published tuning from the FOPDT. Ts into ±2 % of the step, "
                "Ov in % of the step, TV: total variation of u per second over the run.",
                "SIMC PI (Kc = T/(K(τc+θ)), Ti = min(T, 4(τc+θ)), τc = θ) and λ-PI (Kc = "
                "T/(K(λ+θ)), Ti = T, λ = 3θ): references computed by tankctl from the Eq 29 "
                "model (also on Eq 31: a fixed design), run by tankctl's PID law (its "
                "anti-windup is conditional integration, not back-calculation).",
            ],
        )
        for law, gains in GAINS_CASES:
            metrics = results.get(Case(law, gains, plant.key))
            if metrics is not None:
                name = REFERENCE_PI.get(gains, LAW_NAMES[law])
                label = "from the Eq 29 model" if gains in REFERENCE_PI else gains
                table.add([name, label, *(cell(metrics) for _, cell in columns)])
        tables.append(table)
    return tables


_PAPER_CASES = paper_cases()
_GAINS_CASES = tuple(Case(law, g, p) for p in PLANTS for law, g in GAINS_CASES)

TABLES: list[TableSpec] = [
    TableSpec("table2", _PAPER_CASES, table2),
    TableSpec("table3", _PAPER_CASES, table3),
    TableSpec("table4", _PAPER_CASES, table4),
    TableSpec("gains", _GAINS_CASES, gains_table),
]


def all_cases(specs: Sequence[TableSpec]) -> list[Case]:
    """Every run the tables need, each once, in a stable order."""
    seen: dict[Case, None] = {}
    for spec in specs:
        for case in spec.cases:
            seen.setdefault(case, None)
    return list(seen)
