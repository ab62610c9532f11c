"""The profile (``config/profiles/NAME.yaml``): setpoints, disturbances, faults,
duration and plant override of one experiment."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from tankctl.config import typedload
from tankctl.config.rig import Plant
from tankctl.config.run import RunConfig
from tankctl.core.bounds import PERCENT, RUN_D, RUN_T, TAU
from tankctl.core.names import FAULT_KINDS, FAULT_VALUES

__all__ = ["Disturbance", "FaultSpec", "LoadStep", "Profile", "SetpointChange", "ValveChange"]


@dataclass(frozen=True)
class SetpointChange:
    t_s: float = field(default=0.0, metadata=RUN_T)
    pct: float = field(default=0.0, metadata=PERCENT)


@dataclass(frozen=True)
class Disturbance:
    """A measurement offset in the sim: the level the transmitter sees (not the water in
    the tank) is raised by level_pct for duration_s. The paper calls it a level
    disturbance; the profile key is ``disturbances`` (kept so old profiles load)."""

    t_s: float = field(default=0.0, metadata=RUN_T)
    duration_s: float = field(default=10.0, metadata=RUN_D)
    level_pct: float = field(default=1.2, metadata={"ge": -100.0, "le": 100.0})


@dataclass(frozen=True)
class LoadStep:
    """A load disturbance in the sim: u_v volts added at the pump's input (negative: a
    lost inflow, or an extra outflow) from t_s for duration_s (None: to the end)."""

    t_s: float = field(default=0.0, metadata=RUN_T)
    duration_s: float | None = field(default=None, metadata=RUN_D)
    u_v: float = field(default=-0.5, metadata={"ge": -5.0, "le": 5.0})


@dataclass(frozen=True)
class ValveChange:
    """A hand-valve change in the sim: from t_s on, the tank's outflow is outflow_factor
    times the rig's (1: as built; 1.2: the valve opened 20 % more). It lasts until the
    next change."""

    t_s: float = field(default=0.0, metadata=RUN_T)
    outflow_factor: float = field(default=1.0, metadata={"gt": 0.0, "le": 10.0})


@dataclass(frozen=True)
class FaultSpec:
    """A fault injected into the sim at t_s; without duration_s it lasts to the end."""

    kind: str = field(default="nan", metadata={"one_of": FAULT_KINDS})
    t_s: float = field(default=0.0, metadata=RUN_T)
    duration_s: float | None = field(default=None, metadata=RUN_D)
    value: float | None = None
    """Kind-specific size: spike volts, slow_read seconds, disturbance (measurement offset)
    percent, load pump volts, over_range mA."""

    def check(self) -> None:
        if self.value is None:
            return
        rule = FAULT_VALUES.get(self.kind)
        if rule is None:
            raise ValueError(f"fault {self.kind} takes no value")
        _, lowest, what, highest = rule
        if not math.isfinite(self.value) or self.value < lowest:
            raise ValueError(f"fault {self.kind}: the value ({what}) must be >= {lowest:g}")
        if self.value > highest:
            raise ValueError(f"fault {self.kind}: the value ({what}) must be <= {highest:g}")


@dataclass(frozen=True)
class Profile:
    name: str = ""
    description: str = ""
    duration_s: float | None = field(default=None, metadata=RUN_D)
    setpoints: tuple[SetpointChange, ...] = ()
    disturbances: tuple[Disturbance, ...] = ()
    """Measurement offsets (the paper's "level disturbance")."""
    loads: tuple[LoadStep, ...] = ()
    """Load steps at the pump (volts)."""
    valves: tuple[ValveChange, ...] = ()
    """Hand-valve changes (outflow factors) in the sim."""
    faults: tuple[FaultSpec, ...] = ()
    plant: Plant | None = None
    """Replaces the sim rig's plant for this experiment (e.g. the Eq 31 plant)."""
    setpoint_ramp_pct_per_s: float | None = field(default=None, metadata={"gt": 0.0, "le": 1e4})
    """Setpoint changes ramp at this rate (replaces the run config's setting)."""
    setpoint_filter_tau_s: float | None = field(default=None, metadata=TAU)
    """Setpoint changes go through a first-order filter (replaces the run config's)."""

    def check(self) -> None:
        times = [s.t_s for s in self.setpoints]
        if times != sorted(times):
            raise ValueError("setpoints must be in time order")
        valve_times = [v.t_s for v in self.valves]
        if valve_times != sorted(valve_times):
            raise ValueError("valves must be in time order")
        if self.setpoint_ramp_pct_per_s is not None and self.setpoint_filter_tau_s is not None:
            raise ValueError("choose either setpoint_ramp_pct_per_s or setpoint_filter_tau_s")

    def setpoint_path(self, run: RunConfig) -> RunConfig:
        """The run config with this profile's setpoint ramp or filter, if it has one."""
        if self.setpoint_ramp_pct_per_s is not None:
            changes = {"setpoint_ramp_pct_per_s": self.setpoint_ramp_pct_per_s}
            changes["setpoint_filter_tau_s"] = 0.0
        elif self.setpoint_filter_tau_s is not None:
            changes = {"setpoint_filter_tau_s": self.setpoint_filter_tau_s}
            changes["setpoint_ramp_pct_per_s"] = 0.0
        else:
            return run
        return typedload.replace(run, changes, source=f"profile {self.name}")
