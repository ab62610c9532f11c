"""The run config (``config/run.yaml``): the loop, logging, and defaults for flags."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from tankctl.core.bounds import (
    MAX_SPEED,
    MAX_TAU_S,
    MIN_PERIOD_S,
    MIN_SPEED,
    PERCENT,
    RATE,
    RUN_T,
)
from tankctl.core.names import LAWS

__all__ = ["RunConfig", "parse_speed"]


@dataclass(frozen=True)
class RunConfig:
    controller: str = "ntsmc"
    """A built-in law (core.names.LAWS), MODULE:CLASS, or a ``tankctl.laws`` entry point."""
    gains: str = "default"
    rig: str = "sim"
    profile: str | None = None
    setpoint_pct: float | None = field(default=None, metadata=PERCENT)
    period_s: float = field(default=0.1, metadata={"ge": MIN_PERIOD_S, "le": 10.0})
    duration_s: float | None = field(default=None, metadata=RUN_T)
    speed: str = "1"
    """'1' real time, 'N' N times real time (sim only), 'max' lock-step."""
    setpoint_filter_tau_s: float = field(default=0.0, metadata={"ge": 0.0, "le": MAX_TAU_S})
    """First-order setpoint filter; 0 applies steps as steps."""
    setpoint_ramp_pct_per_s: float = field(default=0.0, metadata=RATE)
    """Setpoint ramp rate; 0 applies steps as steps."""
    predictor: Literal["none", "smith"] = "none"
    """Dead-time compensation in front of the law (docs/laws.md): none or a Smith predictor."""
    predictor_model: str | None = None
    """File with a ``predictor:`` FOPDT section (gain, tau_s, dead_time_s), e.g. from
    ``tankctl identify``; default: the rig file's ``predictor:``, else the sim plant's."""
    log_dir: str = "runs"
    log: str | None = None
    queue_capacity: int = field(default=65536, metadata={"ge": 16, "le": 1 << 24})
    writer_interval_s: float = field(default=0.02, metadata={"gt": 0.0, "le": 1.0})
    chunk_interval_s: float = field(default=1.0, metadata={"gt": 0.0, "le": 1.0})
    """A sample reaches the file within this much time: the loss bound if killed."""
    max_consecutive_misses: int = field(default=10, metadata={"ge": 1, "le": 1_000_000})
    status_interval_s: float = field(default=1.0, metadata={"gt": 0.0, "le": 60.0})
    realtime: bool = False
    """SCHED_FIFO, CPU pinning and gc off for the loop thread (where permitted)."""

    def check(self) -> None:
        if self.controller not in LAWS and ":" not in self.controller:
            from tankctl.laws.user import user_law_names

            if self.controller not in user_law_names():
                raise ValueError(
                    f"controller: expected one of {', '.join(LAWS)}, MODULE:CLASS or an "
                    f"installed tankctl.laws entry point, got {self.controller!r}"
                )
        parse_speed(self.speed)
        if self.setpoint_filter_tau_s > 0 and self.setpoint_ramp_pct_per_s > 0:
            raise ValueError("choose either setpoint_filter_tau_s or setpoint_ramp_pct_per_s")


def parse_speed(text: str) -> float:
    """'max' -> inf (lock-step), else a positive finite factor of real time."""
    if text == "max":
        return math.inf
    try:
        if not text.isascii():
            raise ValueError
        value = float(text)
    except ValueError:
        raise ValueError(f"speed must be 1, a factor N or max, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"speed must be 1, a factor N > 0 or max, got {text!r}")
    if not MIN_SPEED <= value <= MAX_SPEED:
        raise ValueError(
            f"speed must be between {MIN_SPEED:g} and {MAX_SPEED:g} times real time "
            f"(or max), got {text!r}"
        )
    return value
