"""The virtual tank's pump drive: command volts → the inflow the plant sees (volts).

A real pump rig puts a drive and a pump between the analog output and the water:

- a VFD ramp: the drive's applied voltage ``a`` moves toward the command by at most
  ``ramp_v_per_s·dt`` per sample (0: at once);
- a dead zone: no flow below ``dead_zone_v``; above it the flow rises linearly to the
  same full scale, effective = full_scale·(a − dz)/(full_scale − dz).

The applied voltage is held over each plant sample (zero-order hold, as the command
is). Both forms live here side by side, written in the same order so they agree to
rounding: ``Actuator`` (one run, for ``SimRig``) and ``ActuatorArray`` (one element
per run, for ``tankctl.batch``). With both effects off (``ActuatorSim.is_ideal``) the
callers skip the actuator entirely, so the paper's plant sees the command bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tankctl.config import ActuatorSim

Array = np.ndarray


def effective_v(applied_v: float, dead_zone_v: float, full_scale_v: float) -> float:
    """The dead zone's map from applied volts to the volts of inflow."""
    if dead_zone_v <= 0.0:
        return applied_v
    if applied_v <= dead_zone_v:
        return 0.0
    return full_scale_v * (applied_v - dead_zone_v) / (full_scale_v - dead_zone_v)


class Actuator:
    """One pump drive; ``step(u_v)`` once per plant sample gives that sample's inflow."""

    def __init__(self, cfg: ActuatorSim, dt_s: float):
        self.cfg = cfg
        self.max_step_v = cfg.ramp_v_per_s * dt_s
        self.applied_v = 0.0

    def step(self, u_v: float) -> float:
        if self.max_step_v > 0.0:
            gap = u_v - self.applied_v
            if abs(gap) <= self.max_step_v:
                self.applied_v = u_v
            else:
                self.applied_v += math.copysign(self.max_step_v, gap)
        else:
            self.applied_v = u_v
        return effective_v(self.applied_v, self.cfg.dead_zone_v, self.cfg.full_scale_v)


class ActuatorArray:
    """``Actuator`` over runs, each with its own drive (ramp 0 / dead zone 0: off)."""

    def __init__(self, cfgs: Sequence[ActuatorSim], dt_s: float):
        self.max_step_v = np.array([c.ramp_v_per_s * dt_s for c in cfgs])
        self.dead_zone_v = np.array([c.dead_zone_v for c in cfgs])
        self.full_scale_v = np.array([c.full_scale_v for c in cfgs])
        self.ramped = self.max_step_v > 0.0
        self.zoned = self.dead_zone_v > 0.0
        self.applied_v = np.zeros(len(cfgs))

    def step(self, u_v: Array) -> Array:
        gap = u_v - self.applied_v
        slewed = np.where(
            np.abs(gap) <= self.max_step_v,
            u_v,
            self.applied_v + np.copysign(self.max_step_v, gap),
        )
        applied: Array = np.where(self.ramped, slewed, u_v)
        self.applied_v = applied
        dz, fs = self.dead_zone_v, self.full_scale_v
        with np.errstate(divide="ignore", invalid="ignore"):
            zoned = np.where(applied <= dz, 0.0, fs * (applied - dz) / (fs - dz))
        out: Array = np.where(self.zoned, zoned, applied)
        return out
