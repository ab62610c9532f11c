"""Run figures as PNG, SVG or PDF (matplotlib, an optional extra: ``pip install 'tankctl[plot]'``).

The paper's per-law layout (its Figs 4–12): on the left, on a shared time axis,
level and setpoint (%), pump output u (V), sliding surface s (in the law's own
units) and error e (%, the same unit as the level); on the right a steady-state
zoom of level and u. Setpoint steps are marked by vertical lines, disturbances
by shaded spans; the title comes from the log's metadata (law, gain set, plant,
date). Several runs can be overlaid (``tankctl plot A B``): then s is drawn
normalised per run when the laws differ, and each run has its own line style.
Uses ``matplotlib.figure.Figure`` directly (no pyplot: no global state, no GUI).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tankctl.analysis.figure import S_UNITS, FigureRun
from tankctl.core.errors import UsageError
from tankctl.core.units import SPAN_V
from tankctl.laws.base import TERM_FIELDS

INSTALL_HINT = "plotting needs matplotlib: pip install 'tankctl[plot]' (or pip install matplotlib)"

FORMATS = (".png", ".svg", ".pdf")
"""What ``savefig`` writes here: raster for the screen, vectors for a thesis."""

PCT_PER_V = 100.0 / SPAN_V
ZOOM_S = 100.0
"""Length of the steady-state zoom: the last 100 s of the final hold (the paper's
Table 4 reads the chattering amplitude in steady state)."""
STYLES = ("-", "--", "-.", ":")
"""Line styles per run: the overlaid runs differ without colour too."""


def figure_class() -> Any:
    """matplotlib's Figure, or one clear line (exit 2) if matplotlib is not installed."""
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise UsageError(INSTALL_HINT) from None
    return Figure


def have_matplotlib() -> bool:
    try:
        figure_class()
    except UsageError:
        return False
    return True


def check_output(path: str | Path) -> Path:
    """A one-line UsageError unless the name ends in one of FORMATS."""
    out = Path(path)
    if out.suffix.lower() not in FORMATS:
        raise UsageError(f"-o {out}: expected a .png, .svg or .pdf file name")
    return out


def title_of(runs: Sequence[FigureRun]) -> str:
    """'NTSMC, gains tuned · plant sim 0.0525·e^-4s/(47s+1) · 2026-12-17 10:04 UTC'."""

    def same(values: list[str]) -> str:
        return values[0] if len(set(values)) == 1 else ""

    laws = " vs ".join(dict.fromkeys(r.label for r in runs))
    parts = [laws]
    for what, value in (
        ("plant", same([r.plant for r in runs])),
        ("", same([r.date for r in runs])),
    ):
        if value:
            parts.append(f"{what} {value}".strip())
    sources = ", ".join(r.source for r in runs if r.source)
    return " · ".join(parts) + (f"\n{sources}" if sources else "")


def zoom_window(run: FigureRun) -> tuple[float, float]:
    """The last ZOOM_S seconds of the final hold: before the first disturbance after the
    last step, or before the end of the run."""
    t = run.samples["t_s"]
    if not len(t):
        return (0.0, 0.0)
    last_step = run.steps[-1][0] if run.steps else float(t[0])
    end = float(t[-1])
    for t_d, _dur, _pct in run.disturbances:
        if last_step < t_d < end:
            end = t_d
            break
    return (max(last_step, end - ZOOM_S), end)


@dataclass(frozen=True)
class RunAxes:
    """The axes of the per-law layout: left, on one time axis; right, the zoom."""

    level: Any
    u: Any
    s: Any
    e: Any
    zoom_level: Any
    zoom_u: Any

    @property
    def left(self) -> tuple[Any, ...]:
        return (self.level, self.u, self.s, self.e)


def plot_runs(
    runs: Sequence[FigureRun],
    path: str | Path,
    *,
    title: str = "",
    t_range_s: tuple[float, float] | None = None,
    components: bool = False,
) -> Path:
    """One figure of ``runs`` (one run: the paper's per-law layout); ``components``
    draws the first run's law terms (``LawTerms``) on the output axis.

    :raises UsageError: ``components`` and the first run has no law terms logged."""
    figure = figure_class()
    out = check_output(path)
    fig = figure(figsize=(12, 9))
    axes = _layout(fig)
    normalise = len({r.law for r in runs}) > 1
    window = zoom_window(runs[0])
    draw_traces(axes, runs, window, t_range_s, normalise=normalise)
    draw_marks(axes, runs[0], t_range_s)
    draw_zoom(axes, runs, window)
    if components and not draw_components(axes, runs[0], t_range_s):
        raise UsageError(
            f"--components: {runs[0].source or 'the log'} has no law terms "
            "(a user's law, or a log written before they were logged)"
        )
    _label(axes, runs[0], normalise=normalise, overlaid=len(runs) > 1)
    fig.suptitle(title or title_of(runs))
    save(fig, out)
    return out


def _layout(fig: Any) -> RunAxes:
    # fixed margins, not the constrained layout: that alone took half the render time
    grid = fig.add_gridspec(
        4,
        2,
        width_ratios=(2.4, 1),
        left=0.075,
        right=0.985,
        top=0.9,
        bottom=0.06,
        hspace=0.1,
        wspace=0.2,
    )
    first = fig.add_subplot(grid[0, 0])
    u, s, e = (fig.add_subplot(grid[i, 0], sharex=first) for i in (1, 2, 3))
    zoom_level = fig.add_subplot(grid[0:2, 1])
    zoom_u = fig.add_subplot(grid[2:4, 1], sharex=zoom_level)
    return RunAxes(first, u, s, e, zoom_level, zoom_u)


def draw_traces(
    axes: RunAxes,
    runs: Sequence[FigureRun],
    window: tuple[float, float],
    t_range_s: tuple[float, float] | None,
    *,
    normalise: bool,
) -> None:
    """Level, u, s and e of every run (and its zoomed level and u), with the setpoint."""
    overlaid = len(runs) > 1
    for i, run in enumerate(runs):
        s = run.samples
        t = s["t_s"]
        sel = np.ones(len(t), dtype=bool)
        if t_range_s is not None:
            sel = (t >= t_range_s[0]) & (t <= t_range_s[1])
        style = STYLES[i % len(STYLES)]
        color = f"C{i}"
        lw = 0.9 if not overlaid else 0.7
        e_pct = s["e_v"] * PCT_PER_V
        axes.level.plot(
            t[sel], s["level_pct"][sel], style, color=color, lw=lw, label=f"level, {run.label}"
        )
        axes.u.plot(
            t[sel],
            s["u_v"][sel],
            style,
            color=color,
            lw=lw * 0.8,
            alpha=0.8 if overlaid else 1.0,
            label=run.label,
        )
        surface = s["s"][sel]
        if normalise:
            ref = (
                float(np.nanpercentile(np.abs(surface), 99)) if np.isfinite(surface).any() else 1.0
            )
            surface = surface / (ref or 1.0)
        axes.s.plot(t[sel], surface, style, color=color, lw=lw, label=run.label)
        axes.e.plot(t[sel], e_pct[sel], style, color=color, lw=lw, label=run.label)
        z = (t >= window[0]) & (t < window[1])
        axes.zoom_level.plot(t[z], s["level_pct"][z], style, color=color, lw=1.0, label=run.label)
        axes.zoom_u.plot(t[z], s["u_v"][z], style, color=color, lw=0.8, label=run.label)
        if i == 0 or not np.array_equal(s["setpoint_pct"], runs[0].samples["setpoint_pct"]):
            for ax, zs in ((axes.level, sel), (axes.zoom_level, z)):
                ax.plot(
                    t[zs],
                    s["setpoint_pct"][zs],
                    color="k",
                    lw=1.1,
                    ls=(0, (6, 2)),
                    drawstyle="steps-post",
                    label="setpoint r" if i == 0 else None,
                )


def draw_marks(axes: RunAxes, first: FigureRun, t_range_s: tuple[float, float] | None) -> None:
    """Steps (vertical lines, labelled), disturbances (shaded spans), the output limits."""
    lo, hi = t_range_s if t_range_s is not None else (-np.inf, np.inf)
    for t_step, pct in first.steps:
        if lo <= t_step <= hi:
            for ax in axes.left:
                ax.axvline(t_step, color="0.35", lw=0.6, ls=":")
            axes.level.annotate(
                f"r → {pct:g} %",
                (t_step, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(3, -12),
                textcoords="offset points",
                fontsize="small",
                bbox={"facecolor": "white", "edgecolor": "none", "pad": 1.0, "alpha": 0.85},
            )
    for t_d, dur, pct in first.disturbances:
        if lo <= t_d <= hi:
            for ax in axes.left:
                ax.axvspan(t_d, t_d + max(dur, 0.5), color="tab:orange", alpha=0.18, lw=0)
            what = f"disturbance {pct:+g} %" if pct else "disturbance"
            axes.level.annotate(
                what,
                (t_d, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(3, -26),
                textcoords="offset points",
                fontsize="small",
                color="tab:brown",
                bbox={"facecolor": "white", "edgecolor": "none", "pad": 1.0, "alpha": 0.85},
            )
    u_lo, u_hi = first.limits_v
    for ax in (axes.u, axes.zoom_u):
        for limit in (u_lo, u_hi):
            ax.axhline(limit, color="0.5", lw=0.5, ls="--")
        ax.set_ylim(u_lo - 0.08 * (u_hi - u_lo), u_hi + 0.08 * (u_hi - u_lo))
    axes.e.axhline(0.0, color="0.5", lw=0.5)


def draw_components(
    axes: RunAxes, run: FigureRun, t_range_s: tuple[float, float] | None
) -> list[str]:
    """The law's terms that add up to u before the clamp, on the output axis (thin
    lines; the axis widened to show them). Returns the names drawn."""
    s = run.samples
    t = s["t_s"]
    sel = np.ones(len(t), dtype=bool)
    if t_range_s is not None:
        sel = (t >= t_range_s[0]) & (t <= t_range_s[1])
    drawn, values = [], []
    for i, name in enumerate(n for n in TERM_FIELDS if n != "r_ref_v"):
        column = s.get(name)
        if column is None or not np.isfinite(column[sel]).any():
            continue
        axes.u.plot(t[sel], column[sel], lw=0.6, color=f"C{i + 4}", label=TERM_LABELS[name])
        drawn.append(name)
        values.append(column[sel])
    ref = s.get("r_ref_v")
    if ref is not None and np.isfinite(ref[sel]).any():
        axes.level.plot(t[sel], ref[sel] * PCT_PER_V, lw=0.8, color="C9", label="y_ref")
        drawn.append("r_ref_v")
    if values:
        every = np.concatenate(values)
        lo, hi = np.nanpercentile(every[np.isfinite(every)], (1, 99))
        u_lo, u_hi = run.limits_v
        lo, hi = min(float(lo), u_lo), max(float(hi), u_hi)
        axes.u.set_ylim(lo - 0.08 * (hi - lo), hi + 0.08 * (hi - lo))
        axes.u.legend(loc="upper right", fontsize="x-small", ncols=len(drawn))
    return drawn


TERM_LABELS = {
    "u_ff_v": "feedforward",
    "u_eq_v": "equivalent control",
    "u_sw_v": "switching term",
    "u_p_v": "P",
    "u_i_v": "I",
    "u_d_v": "D",
}


def draw_zoom(axes: RunAxes, runs: Sequence[FigureRun], window: tuple[float, float]) -> None:
    """The steady-state zoom's limits: centred on the final setpoint, at least ±1 %."""
    first = runs[0]
    z_t = first.samples["t_s"]
    zsel = (z_t >= window[0]) & (z_t < window[1])
    if zsel.any():
        r = float(first.samples["setpoint_pct"][zsel][-1])
        dev = [
            np.nanmax(
                np.abs(
                    run.samples["level_pct"][
                        (run.samples["t_s"] >= window[0]) & (run.samples["t_s"] < window[1])
                    ]
                    - r
                ),
                initial=0.0,
            )
            for run in runs
        ]
        half = max(1.0, 1.15 * float(np.nanmax(dev)))
        axes.zoom_level.set_ylim(r - half, r + half)
    if window[1] > window[0]:
        axes.zoom_level.set_xlim(*window)
    axes.zoom_level.set_title(f"steady state, t = {window[0]:g}–{window[1]:g} s", fontsize="medium")


def _label(axes: RunAxes, first: FigureRun, *, normalise: bool, overlaid: bool) -> None:
    import matplotlib.ticker as mticker

    axes.level.set_ylabel("level θ and setpoint r (%)")
    axes.u.set_ylabel("pump output u (V)")
    if normalise:
        axes.s.set_ylabel("s / P99|s| of each law\n(normalised, no unit)")
    else:
        axes.s.set_ylabel(
            f"sliding surface s ({S_UNITS.get(first.law, '?')})"
            + ("\nPID: s = e" if first.law == "pid" else "")
        )
    axes.e.set_ylabel("error e = r − θ (%)")
    axes.e.set_xlabel("time (s)")
    for ax in axes.left[:-1]:
        ax.tick_params(labelbottom=False)
    axes.zoom_level.set_ylabel("level θ and setpoint r (%)")
    axes.zoom_level.tick_params(labelbottom=False)
    axes.zoom_u.set_ylabel("pump output u (V)")
    axes.zoom_u.set_xlabel("time (s)")
    for ax in (*axes.left, axes.zoom_level, axes.zoom_u):
        ax.grid(True, lw=0.3)
        ax.yaxis.set_major_locator(mticker.MaxNLocator(6))
    axes.level.legend(loc="center right", fontsize="small")
    if overlaid:
        axes.s.legend(loc="upper right", fontsize="x-small")


def save(fig: Any, out: Path) -> None:
    """PNG at 110 dpi; SVG and PDF as vectors with the text kept as text (editable,
    searchable in a thesis), not as outlines."""
    from matplotlib import rc_context

    with rc_context({"svg.fonttype": "none", "pdf.fonttype": 42}):
        fig.savefig(out, dpi=110)


def plot_fit(
    t_s: np.ndarray,
    y_v: np.ndarray,
    u_v: np.ndarray,
    models: Sequence[tuple[str, np.ndarray]],
    path: str | Path,
    *,
    title: str = "",
) -> Path:
    """Identification: the measured step response with each fitted model on top."""
    figure = figure_class()
    fig = figure(figsize=(10, 6), layout="constrained")
    ax_y, ax_u = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
    ax_y.plot(t_s, y_v, color="0.4", linewidth=0.8, label="measured")
    for label, model in models:
        ax_y.plot(t_s, model, linewidth=1.2, label=label)
    return _finish_identification(
        fig, ax_y, ax_u, t_s, u_v, path, title=title, y_label="level (V)", t_label="time (s)"
    )


@dataclass(frozen=True)
class StaircasePoint:
    """One step of a staircase for ``plot_staircase``: its span on the plot's clock and
    the local FOPDT's prediction over it, with the label written beside it."""

    t_s: np.ndarray
    level_v: np.ndarray
    label: str


def plot_staircase(
    t_s: np.ndarray,
    y_v: np.ndarray,
    u_v: np.ndarray,
    models: Sequence[tuple[str, np.ndarray]],
    points: Sequence[StaircasePoint],
    path: str | Path,
    *,
    title: str = "",
) -> Path:
    """Staircase identification: the measured level (% of span) and output (V), each
    whole-staircase model simulated from the logged output on top, and each step's own
    FOPDT over its segment, its K, T, t_d written at the step."""
    figure = figure_class()
    fig = figure(figsize=(11, 7), layout="constrained")
    ax_y, ax_u = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
    ax_y.plot(t_s, y_v * PCT_PER_V, color="0.55", linewidth=1.6, label="measured")
    for i, (label, model) in enumerate(models):
        ax_y.plot(t_s, model * PCT_PER_V, linewidth=1.0, linestyle=STYLES[i % 4], label=label)
    for i, p in enumerate(points):
        ax_y.plot(
            p.t_s,
            p.level_v * PCT_PER_V,
            color="k",
            linewidth=1.0,
            linestyle=":",
            label="per-step FOPDT (least squares on its segment)" if i == 0 else None,
        )
        ax_y.annotate(
            p.label,
            (float(p.t_s[0]), float(p.level_v[-1]) * PCT_PER_V),
            xytext=(4, 4),
            textcoords="offset points",
            fontsize="x-small",
        )
    return _finish_identification(
        fig, ax_y, ax_u, t_s, u_v, path, title=title,
        y_label="level (% of span)", t_label="time from the first step (s)",
    )  # fmt: skip


def _finish_identification(
    fig: Any,
    ax_y: Any,
    ax_u: Any,
    t_s: np.ndarray,
    u_v: np.ndarray,
    path: str | Path,
    *,
    title: str,
    y_label: str,
    t_label: str,
) -> Path:
    """The identification figures' common part: the level axis's labels, the pump's
    axis, the title, and the file."""
    ax_y.set_ylabel(y_label)
    ax_y.legend(loc="lower right", fontsize="small")
    ax_y.grid(True, linewidth=0.3)
    ax_u.plot(t_s, u_v, color="C3", linewidth=0.8)
    ax_u.set_ylabel("pump u (V)")
    ax_u.set_xlabel(t_label)
    ax_u.grid(True, linewidth=0.3)
    if title:
        fig.suptitle(title)
    out = check_output(path)
    save(fig, out)
    return out
