"""The paper's panels as PNG (matplotlib, an optional extra: ``pip install 'tankctl[plot]'``).

Panels, one under the other on a shared time axis: level and setpoint (%), pump
output (V), sliding surface s, error e (V). Several runs are overlaid. Uses
``matplotlib.figure.Figure`` directly (no pyplot: no global state, no GUI).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tankctl.core.errors import UsageError

INSTALL_HINT = "plotting needs matplotlib: pip install 'tankctl[plot]' (or pip install matplotlib)"

PANELS = (
    ("level_pct", "level (%)"),
    ("u_v", "pump output u (V)"),
    ("s", "sliding surface s\n(PID: e)"),
    ("e_v", "error e (V)"),
)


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


def plot_runs(
    runs: Sequence[tuple[str, dict[str, np.ndarray]]],
    path: str | Path,
    *,
    title: str = "",
    t_range_s: tuple[float, float] | None = None,
) -> Path:
    """Overlay ``(label, sample columns)`` of several runs on the four panels."""
    figure = figure_class()
    fig = figure(figsize=(10, 9), layout="constrained")
    axes = fig.subplots(len(PANELS), 1, sharex=True)
    setpoints_drawn: list[np.ndarray] = []
    for label, s in runs:
        t = s["t_s"]
        sel = slice(None)
        if t_range_s is not None:
            sel = (t >= t_range_s[0]) & (t <= t_range_s[1])  # type: ignore[assignment]
        for ax, (name, _) in zip(axes, PANELS, strict=True):
            ax.plot(t[sel], s[name][sel], linewidth=0.8, label=label)
        sp = s["setpoint_pct"][sel]
        if not any(len(d) == len(sp) and np.array_equal(d, sp) for d in setpoints_drawn):
            axes[0].plot(
                t[sel], sp, "k--", linewidth=0.8, label="setpoint" if not setpoints_drawn else None
            )
            setpoints_drawn.append(sp)
    for ax, (_, ylabel) in zip(axes, PANELS, strict=True):
        ax.set_ylabel(ylabel)
        ax.grid(True, linewidth=0.3)
    axes[0].legend(loc="lower right", fontsize="small")
    axes[-1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    out = Path(path)
    fig.savefig(out, dpi=110)
    return out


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
    ax_y.set_ylabel("level (V)")
    ax_y.legend(loc="lower right", fontsize="small")
    ax_y.grid(True, linewidth=0.3)
    ax_u.plot(t_s, u_v, color="C3", linewidth=0.8)
    ax_u.set_ylabel("pump u (V)")
    ax_u.set_xlabel("time (s)")
    ax_u.grid(True, linewidth=0.3)
    if title:
        fig.suptitle(title)
    out = Path(path)
    fig.savefig(out, dpi=110)
    return out
