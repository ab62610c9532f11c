"""Metrics for people: rich tables on the terminal, Markdown for reports."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from tankctl.analysis.metrics import LoopTiming, Percentiles
from tankctl.analysis.steps import RunMetrics
from tankctl.analysis.tables import Table, num


def _level(x: float) -> str:
    text = f"{x:.1f}"
    return "0.0" if text == "-0.0" else text


def _pct(p: Percentiles, unit: str = "µs") -> str:
    if p.max is None:
        return "—"
    return f"{p.p50:.0f} / {p.p99:.0f} / {p.max:.0f} {unit}"


def _initial(m: RunMetrics) -> str:
    c = m.chattering
    if c.initial_at_max_s is None:
        return "never at u_max"
    return f"{c.initial_at_max_s:.1f} s (from {c.initial_at_max_from_s:g} s)"


def summary_rows(m: RunMetrics) -> list[tuple[str, str]]:
    """One (metric, value) per line: what ``compare`` puts side by side."""
    rows: list[tuple[str, str]] = []
    for n, st in enumerate(m.steps, 1):
        rows += [
            (
                f"step {n}",
                f"{_level(st.level_at_step_pct)} → {st.target_pct:g} % at {st.t_step_s:g} s",
            ),
            (f"step {n} rise", num(st.rise_time_s, 1, "not reached") + " s"),
            (f"step {n} settling", _settling(st.settling_time_s) + f" (±{st.band_pct:.2f} %)"),
            (f"step {n} overshoot", f"{st.overshoot_pct:.2f} %"),
        ]
    for n, d in enumerate(m.disturbances, 1):
        rows.append(
            (f"disturbance {n} peak dev", f"{d.peak_deviation_pct:+.2f} % at {d.t_peak_s:.0f} s")
        )
    e, c = m.errors, m.chattering
    rows += [
        ("IAE (target)", f"{e.iae_v_s:.2f} V·s"),
        ("ISE (target)", f"{e.ise_v2_s:.2f} V²·s"),
        ("MSE (target)", f"{e.mse_v2:.4f} V²"),
        ("IAE (setpoint path)", _path_iae(m, 2)),
        (
            f"chattering {c.window_start_s:g}–{c.window_end_s:g} s",
            "—" if c.amplitude_v is None else f"±{c.amplitude_v:.3f} V about {c.centre_v:.2f} V",
        ),
        ("TV of u", f"{c.tv_v_per_s:.3f} V/s"),
        ("initial time at u_max", _initial(m)),
        ("time at u_min / u_max", f"{c.at_min_s:.1f} / {c.at_max_s:.1f} s"),
        ("missed deadlines", str(m.timing.misses)),
        ("dropped / lost samples", _losses(m.timing)),
        ("lateness p50/p99/max", _pct(m.timing.lateness_us)),
    ]
    return rows


def _losses(tm: LoopTiming) -> str:
    dropped = "—" if tm.dropped is None else str(tm.dropped)
    return f"{dropped} / {0 if tm.lost is None else tm.lost}"


def _path_iae(m: RunMetrics, digits: int) -> str:
    """IAE against the ramp/filter path; marked when it is the target (plain steps)."""
    p = m.path_errors
    if p is None:
        return "—"
    same = abs(p.iae_v_s - m.errors.iae_v_s) <= 1e-9 * max(1.0, abs(p.iae_v_s))
    return f"{p.iae_v_s:.{digits}f} V·s" + (" (no ramp/filter: = target)" if same else "")


def _settling(x: float | None) -> str:
    return "not settled" if x is None else f"{x:.1f} s"


def _console() -> Any:
    from rich.console import Console

    console = Console(highlight=False)
    if not console.is_terminal:
        console.width = 120  # piped or redirected: no wrapping in 80 columns
    return console


def print_metrics(m: RunMetrics, console: Any = None) -> None:
    """``tankctl analyze``: steps, disturbances, error indices, chattering, loop timing."""
    from rich.table import Table as RichTable

    con = console or _console()
    i = m.info
    con.print(
        f"[bold]{i.label}[/]  {i.controller or '?'} (gains {i.gains or '?'}) · "
        f"{i.plant or i.backend or '?'} · profile {i.profile or '—'} · period {i.period_s:g} s · "
        f"{m.timing.samples} samples"
    )
    con.print(f"[dim]{m.options.describe()}[/]")

    steps = RichTable(title="setpoint steps", title_justify="left")
    for col in ("t (s)", "from → to (%)", "rise (s)", "settling (s)", "band (±%)",
                "overshoot (%)", "final (%)"):  # fmt: skip
        steps.add_column(col, justify="right")
    for st in m.steps:
        steps.add_row(
            f"{st.t_step_s:g}",
            f"{_level(st.level_at_step_pct)} → {st.target_pct:g}",
            num(st.rise_time_s, 1, "not reached"),
            num(st.settling_time_s, 1, "not settled"),
            f"{st.band_pct:.2f}",
            f"{st.overshoot_pct:.2f}",
            f"{st.final_pct:.2f}",
        )
    con.print(steps if m.steps else "no setpoint steps")

    if m.disturbances:
        dist = RichTable(title="disturbances", title_justify="left")
        for col in ("t (s)", "duration (s)", "peak level − setpoint (%)", "at (s)",
                    "largest deviation before (%)"):  # fmt: skip
            dist.add_column(col, justify="right")
        for d in m.disturbances:
            dist.add_row(
                f"{d.t_start_s:g}",
                f"{d.duration_s:g}",
                f"{d.peak_deviation_pct:+.2f}",
                f"{d.t_peak_s:.1f}",
                num(d.before_pct, 2),
            )
        con.print(dist)

    e, c, tm = m.errors, m.chattering, m.timing
    other = RichTable(title="error indices, chattering, loop", title_justify="left")
    other.add_column("metric")
    other.add_column("value", justify="right")
    for name, value in (
        ("IAE = ∫|e|dt, e = target − level", f"{e.iae_v_s:.3f} V·s"),
        ("ISE = ∫e²dt", f"{e.ise_v2_s:.3f} V²·s"),
        ("MSE = mean e²", f"{e.mse_v2:.5f} V²"),
        ("IAE on the setpoint path the law sees (ramp/filter)", _path_iae(m, 3)),
        (
            f"u amplitude (half p-p), {c.window_start_s:g}–{c.window_end_s:g} s",
            "—" if c.amplitude_v is None else f"±{c.amplitude_v:.3f} V about {c.centre_v:.3f} V",
        ),
        ("total variation of u", f"{c.tv_v_per_s:.3f} V/s (window {num(c.window_tv_v_per_s, 3)})"),
        ("initial time at u_max", _initial(m)),
        ("time at u_min / u_max", f"{c.at_min_s:.1f} / {c.at_max_s:.1f} s of {c.run_s:.1f} s"),
        ("missed deadlines", str(tm.misses)),
        ("dropped samples (log queue full)", "—" if tm.dropped is None else str(tm.dropped)),
        ("lost samples (log writer died)", "0" if tm.lost is None else str(tm.lost)),
        ("lateness p50/p99/max", _pct(tm.lateness_us)),
        ("cycle p50/p99/max", _pct(tm.cycle_us)),
        ("law p50/p99/max", _pct(tm.law_us)),
    ):
        other.add_row(name, value)
    con.print(other)
    for note in m.notes:
        con.print(f"[yellow]note:[/] {note}")


def labels(metrics: Sequence[RunMetrics]) -> list[str]:
    names = [m.info.label or f"run {n}" for n, m in enumerate(metrics, 1)]
    if len(set(names)) < len(names):
        names = [f"{n}: {name}" for n, name in enumerate(names, 1)]
    return names


def print_comparison(metrics: Sequence[RunMetrics], console: Any = None) -> None:
    """``tankctl compare``: one row per metric, one column per run."""
    from rich.table import Table as RichTable

    con = console or _console()
    table = RichTable(title="metrics side by side", title_justify="left")
    table.add_column("metric")
    runs = labels(metrics)
    for label in runs:
        table.add_column(label, justify="right")
    heads = [("controller", [f"{m.info.controller} ({m.info.gains})" for m in metrics]),
             ("plant / backend", [m.info.plant or m.info.backend for m in metrics])]  # fmt: skip
    rows: dict[str, list[str]] = {}
    for col, m in enumerate(metrics):
        for name, value in summary_rows(m):
            rows.setdefault(name, [""] * len(metrics))[col] = value
    for name, values in heads + list(rows.items()):
        table.add_row(name, *[v or "—" for v in values])
    con.print(table)
    con.print(f"[dim]{metrics[0].options.describe()}[/]")


def print_table(table: Table, console: Any = None) -> None:
    from rich.table import Table as RichTable

    con = console or _console()
    out = RichTable(title=table.title, title_justify="left")
    for n, col in enumerate(table.columns):
        out.add_column(col, justify="left" if n < 2 else "right")
    for n, row in enumerate(table.rows):
        out.add_row(*row, style="italic dim" if n in table.reference_rows else None)
    con.print(out)
    for note in table.notes:
        con.print(f"[dim]{note}[/]")


def markdown_table(table: Table) -> str:
    """The same table in Markdown; the paper's rows in italics."""
    lines = [f"**{table.title}**", ""]
    lines.append("| " + " | ".join(table.columns) + " |")
    lines.append(
        "|" + "|".join("---" if n < 2 else "---:" for n in range(len(table.columns))) + "|"
    )
    for n, row in enumerate(table.rows):
        cells = [f"*{c}*" if n in table.reference_rows and c else c for c in row]
        lines.append("| " + " | ".join(cells) + " |")
    if table.notes:
        lines.append("")
        lines.append("\n\n".join(table.notes))
    return "\n".join(lines) + "\n"
