"""What a run figure needs besides the samples: who, what, when, and the marks.

Built from a log (``from_log``: the ``run`` metadata, the setpoint events, the
resolved config) or from a reproduce case, so ``tankctl plot`` and
``tankctl reproduce`` draw the same figure.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from tankctl.core.names import LAWS

if TYPE_CHECKING:
    from tankctl.log.read import RunData

LAW_TITLES = {"smc": "SMC", "tsmc": "TSMC", "ntsmc": "NTSMC", "pid": "PID", "smcr": "SMCr"}
S_UNITS = {
    "smc": "V/s",  # s = ė + γe, e in volts
    "tsmc": "V/s",
    "ntsmc": "V/s",
    "smcr": "%/s",  # Camacho–Smith surface, in percent of span
    "pid": "V",  # no surface: the error
}
assert set(S_UNITS) >= set(LAWS)


@dataclass
class FigureRun:
    samples: dict[str, np.ndarray]
    law: str
    gains: str = ""
    plant: str = ""
    """Plant in words (the sim's FOPDT, or the hardware rig)."""
    date: str = ""
    """Start of the run, 'YYYY-MM-DD HH:MM UTC' (empty for a simulation in memory)."""
    source: str = ""
    """Log file name or the reproduce case."""
    steps: list[tuple[float, float]] = field(default_factory=list)
    """(t_s, new setpoint %)."""
    disturbances: list[tuple[float, float, float]] = field(default_factory=list)
    """(t_s, duration_s, level %)."""
    limits_v: tuple[float, float] = (0.0, 5.0)

    @property
    def law_title(self) -> str:
        return LAW_TITLES.get(self.law, self.law)

    @property
    def label(self) -> str:
        return f"{self.law_title} ({self.gains})" if self.gains else self.law_title


def _date(start_utc: str) -> str:
    """'2026-12-17T10:04:05.123Z' -> '2026-12-17 10:04 UTC' (as given when unparsable)."""
    text = start_utc.strip()
    if len(text) >= 16 and text[10] in "T ":
        return f"{text[:10]} {text[11:16]} UTC"
    return text


def disturbances_of(config: dict[str, object] | None) -> list[tuple[float, float, float]]:
    """(t_s, duration_s, level %) of the sim's level disturbances (profile and --fault)."""
    import math

    found: list[tuple[float, float, float]] = []
    if not isinstance(config, dict):
        return found
    profile = config.get("profile") or {}
    assert isinstance(profile, dict)
    for d in profile.get("disturbances") or ():
        found.append(
            (float(d["t_s"]), float(d.get("duration_s") or 0.0), float(d.get("level_pct", 0.0)))
        )
    effective = config.get("effective") or {}
    assert isinstance(effective, dict)
    for f in effective.get("faults") or ():
        if f.get("kind") == "disturbance":
            dur = float(f.get("duration_s") or math.inf)
            found.append((float(f["t_s"]), dur, float(f.get("value") or 0.0)))
    return sorted(set(found))


def from_log(data: RunData) -> FigureRun:
    from tankctl.analysis.steps import (
        limits_from_config,
        plant_name,
        steps_from_column,
        steps_from_events,
    )

    run = data.run
    s = data.samples
    backend = run.get("backend", "")
    if backend == "sim":
        plant = f"sim {plant_name(data.config)}".strip()
    else:
        plant = run.get("rig_description") or backend or "?"
    return FigureRun(
        samples=s,
        law=run.get("controller", "?"),
        gains=run.get("gains", ""),
        plant=plant,
        date=_date(run.get("start_utc", "")),
        source=data.path.name,
        steps=steps_from_events(data.events) or steps_from_column(s["t_s"], s["setpoint_pct"]),
        disturbances=disturbances_of(data.config),
        limits_v=limits_from_config(data.config),
    )
