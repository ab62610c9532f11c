"""Typed, frozen configuration and where its files live (SPEC §2 "Config").

Each file owns its part:

- rig file (``hardware/NAME.yaml``): backend, plant (sim), sensor chain,
  scaling/calibration, output limits, alarms, sensor validation;
- gain set (``config/gains/NAME.yaml``): law model and law parameters;
- profile (``config/profiles/NAME.yaml``): setpoints, disturbances, faults,
  duration, plant override;
- run config (``config/run.yaml``): loop, logging and defaults for flags.

Command-line flags override them; the resolved result goes into every log.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from tankctl import typedload
from tankctl.errors import ConfigError
from tankctl.names import LAWS as LAWS  # re-exported: most code takes them from here
from tankctl.units import NE43_HIGH_V, ma_to_v

LawName = Literal["ntsmc", "tsmc", "smc", "pid", "smcr"]

_POS = {"gt": 0.0}
_NONNEG = {"ge": 0.0}
_PCT = {"ge": 0.0, "le": 100.0}


# --- plant models (sim backend) ------------------------------------------------------------


@dataclass(frozen=True)
class FopdtPlant:
    """Eq 29: G(s) = gain·e^(−dead_time·s)/(tau·s + 1), level volts per pump volt."""

    model: Literal["fopdt"] = "fopdt"
    gain: float = field(default=0.64, metadata=_POS)
    tau_s: float = field(default=35.0, metadata=_POS)
    dead_time_s: float = field(default=4.0, metadata=_NONNEG)
    initial_level_pct: float = field(default=0.0, metadata=_PCT)


@dataclass(frozen=True)
class SecondOrderPlant:
    """Eq 30/32: θ'' = −a·θ' − b·θ + c·u (the Taylor reduction the laws are built on)."""

    model: Literal["second_order"] = "second_order"
    a: float = field(default=0.2744, metadata=_NONNEG)
    b: float = field(default=0.0061, metadata=_POS)
    c: float = field(default=0.0049, metadata=_POS)
    initial_level_pct: float = field(default=0.0, metadata=_PCT)


@dataclass(frozen=True)
class TorricelliPlant:
    """Nonlinear tank area·dh/dt = k_pump·u(t − L) − k_valve·√h, h in volts of span.

    Its physical constants are derived so that a ``step_v`` step from empty, fitted
    with the two-point method (Eq 28), gives back the identified gain, time constant
    and dead time (SPEC §4): see ``tankctl.hal.plants.torricelli_constants``.
    """

    model: Literal["torricelli"] = "torricelli"
    identified_gain: float = field(default=0.64, metadata=_POS)
    identified_tau_s: float = field(default=35.0, metadata=_POS)
    identified_dead_time_s: float = field(default=4.0, metadata=_NONNEG)
    step_v: float = field(default=3.5, metadata={"gt": 0.0, "le": 5.0})
    initial_level_pct: float = field(default=0.0, metadata=_PCT)


Plant = FopdtPlant | SecondOrderPlant | TorricelliPlant


@dataclass(frozen=True)
class SensorSim:
    """The simulated level-transmitter chain: 4–20 mA → I/V → AI (SPEC §4)."""

    noise_rms_v: float = field(default=0.002, metadata=_NONNEG)
    offset_v: float = 0.0
    ai_min_v: float = -10.0
    ai_max_v: float = 10.0
    bits: int = field(default=12, metadata={"ge": 1, "le": 24})
    latency_s: float = field(default=0.0, metadata={"ge": 0.0, "le": 10.0})

    def check(self) -> None:
        if self.ai_min_v >= self.ai_max_v:
            raise ValueError("sensor.ai_min_v must be below sensor.ai_max_v")


@dataclass(frozen=True)
class SimHardware:
    backend: Literal["sim"] = "sim"
    plant: Plant = field(default_factory=FopdtPlant)
    sensor: SensorSim = field(default_factory=SensorSim)
    seed: int = field(default=1, metadata=_NONNEG)


@dataclass(frozen=True)
class DaqmxHardware:
    """The rig through NI-DAQmx: one AI voltage channel (level), one AO voltage channel (pump).

    Physical channels are ``device/ai_channel`` and ``device/ao_channel``. The AI range
    must see the NE43 fault signals (−1.25 V for a broken loop, > 5.31 V over-range),
    hence ±10 V by default. Software-timed single-point I/O, paced by the runtime's clock.
    """

    backend: Literal["daqmx"] = "daqmx"
    device: str = "Dev1"
    """Device name as NI MAX shows it (``tankctl devices``)."""
    product_type: str = ""
    """Expected product (e.g. PCI-6024E); open refuses another one. Empty: any device."""
    ai_channel: str = "ai0"
    ao_channel: str = "ao0"
    terminal: Literal["RSE", "NRSE", "DIFF"] = "RSE"
    """AI terminal configuration (hardware/wiring.md says which one the wiring needs)."""
    ai_min_v: float = -10.0
    ai_max_v: float = 10.0
    ao_min_v: float = 0.0
    """AO range asked of the driver (an E Series AO is ±10 V whatever is asked)."""
    ao_max_v: float = 5.0
    timeout_s: float = field(default=0.5, metadata={"gt": 0.0, "le": 10.0})
    """Timeout of one read or write call."""
    watchdog: Literal["auto", "off", "required"] = "auto"
    """DAQmx watchdog that sets the AO to 0 V if the loop stops: auto = use it where the
    device has one (cDAQ), required = refuse to open without one, off = do not try."""
    watchdog_timeout_s: float = field(default=1.0, metadata={"gt": 0.0, "le": 60.0})
    watchdog_device: str = ""
    """Device that owns the watchdog timer (a cDAQ chassis, e.g. cDAQ1); empty: ``device``."""

    def check(self) -> None:
        if not self.device.strip():
            raise ValueError("hardware.device must name a device (see tankctl devices)")
        if self.ai_min_v >= self.ai_max_v:
            raise ValueError("hardware.ai_min_v must be below hardware.ai_max_v")
        if self.ao_min_v >= self.ao_max_v:
            raise ValueError("hardware.ao_min_v must be below hardware.ao_max_v")
        if self.ai_min_v > ma_to_v(0.0) or self.ai_max_v <= NE43_HIGH_V:
            raise ValueError(
                f"AI range {self.ai_min_v:g}..{self.ai_max_v:g} V cannot see the NE43 fault "
                f"signals ({ma_to_v(0.0):g} V for a broken loop, above {NE43_HIGH_V:g} V for "
                "over-range): use ai_min_v: -10, ai_max_v: 10"
            )

    @property
    def ai_physical(self) -> str:
        return f"{self.device}/{self.ai_channel}"

    @property
    def ao_physical(self) -> str:
        return f"{self.device}/{self.ao_channel}"


Hardware = SimHardware | DaqmxHardware


@dataclass(frozen=True)
class Scaling:
    """AI volts → level: level_v = gain·(ai_raw_v − offset_v). Nominal: gain 1, offset 0."""

    gain: float = field(default=1.0, metadata=_POS)
    offset_v: float = 0.0


@dataclass(frozen=True)
class OutputLimits:
    u_min_v: float = field(default=0.0, metadata={"ge": 0.0, "le": 5.0})
    u_max_v: float = field(default=5.0, metadata={"ge": 0.0, "le": 5.0})

    def check(self) -> None:
        if self.u_min_v >= self.u_max_v:
            raise ValueError("output.u_min_v must be below output.u_max_v")


@dataclass(frozen=True)
class Alarms:
    """Level alarms (percent). HH trips the pump; setpoints above H are refused."""

    hh_pct: float = field(default=90.0, metadata=_PCT)
    h_pct: float = field(default=80.0, metadata=_PCT)
    l_pct: float = field(default=5.0, metadata=_PCT)
    ll_pct: float = field(default=2.0, metadata=_PCT)
    deadband_pct: float = field(default=1.0, metadata=_NONNEG)
    delay_s: float = field(default=2.0, metadata=_NONNEG)

    def check(self) -> None:
        if not self.ll_pct <= self.l_pct < self.h_pct <= self.hh_pct:
            raise ValueError("alarms must satisfy ll_pct <= l_pct < h_pct <= hh_pct")


@dataclass(frozen=True)
class Validation:
    """Sensor validation (NAMUR NE43) and loop-health trips."""

    persistence_s: float = field(default=0.5, metadata=_NONNEG)
    """An NE43 fault (below 3.6 mA, above 21 mA) trips once it lasts this long."""
    stuck_s: float = field(default=0.0, metadata=_NONNEG)
    """A reading that does not change for this long is a fault; 0 turns it off."""
    no_response_s: float = field(default=20.0, metadata=_NONNEG)
    """Pump-failure check: how long the output must be high enough to raise the level
    (see no_response_gain) while the level falls; 0 turns it off."""
    no_response_gain: float = field(default=0.32, metadata={"gt": 0.0, "le": 10.0})
    """The lowest plant gain (level V per pump V) the check assumes: the output u is
    'high enough' when no_response_gain·u is above the level by no_response_drop_pct.
    Half the identified 0.64 covers the nonlinear tank's lower gain at low level."""
    no_response_drop_pct: float = field(default=2.0, metadata={"gt": 0.0, "le": 100.0})
    """How far the level must fall below its highest value to count as no response
    (above the paper's 1.2 % disturbance)."""


@dataclass(frozen=True)
class RigConfig:
    name: str = "sim"
    description: str = ""
    hardware: Hardware = field(default_factory=SimHardware)
    scaling: Scaling = field(default_factory=Scaling)
    output: OutputLimits = field(default_factory=OutputLimits)
    alarms: Alarms = field(default_factory=Alarms)
    validation: Validation = field(default_factory=Validation)
    predictor: PredictorModel | None = None
    """The identified model for ``--predictor smith`` (default: the sim plant's)."""

    def check(self) -> None:
        hw = self.hardware
        out = self.output
        if isinstance(hw, DaqmxHardware) and not (
            hw.ao_min_v <= out.u_min_v and out.u_max_v <= hw.ao_max_v
        ):
            raise ValueError(
                f"output limits {out.u_min_v:g}..{out.u_max_v:g} V are outside the AO range "
                f"{hw.ao_min_v:g}..{hw.ao_max_v:g} V of hardware"
            )


# --- gain sets --------------------------------------------------------------------------------


@dataclass(frozen=True)
class LawModel:
    """θ'' = −a·θ' − b·θ + c·u. Default: the paper's Eq 30 numbers."""

    a: float = field(default=0.2744, metadata=_NONNEG)
    b: float = field(default=0.0061, metadata=_NONNEG)
    c: float = field(default=0.0049, metadata=_POS)


@dataclass(frozen=True)
class SmcGains:
    gamma: float = field(default=0.2, metadata=_POS)
    rho: float = field(default=3.2, metadata=_NONNEG)
    phi: float = field(default=0.0, metadata=_NONNEG)
    """Boundary layer: sat(s/phi) instead of sgn(s); 0 keeps the paper's sgn."""
    derivative_tau_s: float | None = field(default=None, metadata=_POS)
    """This law's derivative filter τ; None: the gain set's ``derivative_tau_s``."""


@dataclass(frozen=True)
class TsmcGains:
    p: int = field(default=3, metadata={"ge": 1})
    q: int = field(default=1, metadata={"ge": 1})
    beta: float = field(default=0.2, metadata=_POS)
    w: float = field(default=3.2, metadata=_NONNEG)
    omega: float = field(default=0.035, metadata=_POS)
    eps: float = field(default=1e-3, metadata=_POS)
    """Singularity guard on |e| in the (q/p − 1) power (1e-3 V works, 1e-6 does not)."""
    derivative_tau_s: float | None = field(default=None, metadata=_POS)
    """This law's derivative filter τ; None: the gain set's ``derivative_tau_s``."""

    def check(self) -> None:
        if self.q >= self.p:
            raise ValueError("tsmc needs q < p (0 < q/p < 1)")


@dataclass(frozen=True)
class NtsmcGains:
    alpha: float = field(default=0.1, metadata={"gt": 0.0, "lt": 1.0})
    beta: float = field(default=0.35, metadata={"gt": 0.0, "lt": 1.0})
    h1: float = field(default=3.8, metadata=_NONNEG)
    h2: float = field(default=2.068, metadata=_NONNEG)
    h3: float = field(default=0.5, metadata=_NONNEG)
    h4: float = field(default=2.75, metadata=_NONNEG)
    k: float = field(default=1.5, metadata=_NONNEG)
    omega: float = field(default=0.035, metadata=_POS)
    derivative_tau_s: float | None = field(default=None, metadata=_POS)
    """This law's derivative filter τ; None: the gain set's ``derivative_tau_s``."""
    setpoint_weight: float = field(default=1.0, metadata={"ge": 0.0, "le": 2.0})
    """Two-degree-of-freedom weight w: the g term of the output sees w·r − θ, the
    integral I still integrates g of the true error (added to the paper's law; 1: off)."""
    tracking_s: float = field(default=0.0, metadata=_NONNEG)
    """Back-calculation anti-windup: while clamped, I also moves toward the value that
    puts the output at the limit with this time constant (added; 0: the freeze rule)."""
    model_weight_a: float = field(default=1.0, metadata={"ge": 0.0, "le": 1.0})
    """Share of the equivalent control's A·θ̇ term in u (added; 1: the paper's). The
    term cancels the plant's own damping: with dead time that cancellation is fragile."""
    model_weight_b: float = field(default=1.0, metadata={"ge": 0.0, "le": 1.0})
    """Share λb of the equivalent control's B·θ term in u (added; 1: the paper's). At 1
    it cancels the plant's self-regulation (positive feedback of θ/K): a plant with a
    larger gain than the model's is then open-loop unstable."""
    feedforward_weight: float = field(default=0.0, metadata={"ge": 0.0, "le": 1.0})
    """φ: u gains B·φ·r/C, a feedforward of the target's steady-state input (added;
    0: the paper's law)."""
    setpoint_tau_s: float = field(default=0.0, metadata=_NONNEG)
    """The gain set's setpoint filter for this law (used when the run and profile set no
    setpoint ramp or filter; added; 0: steps as steps)."""


@dataclass(frozen=True)
class PidGains:
    """Parallel PID on e, derivative on the filtered measurement."""

    kp: float = field(default=1.0, metadata=_NONNEG)
    ki: float = field(default=0.05, metadata=_NONNEG)
    """Integral gain, volts per (volt·second)."""
    kd: float = field(default=0.0, metadata=_NONNEG)
    """Derivative gain, volts per (volt/second)."""
    derivative_tau_s: float | None = field(default=None, metadata=_POS)
    """This law's derivative filter τ; None: the gain set's ``derivative_tau_s``."""
    tracking_s: float = field(default=0.0, metadata=_NONNEG)
    """Back-calculation anti-windup time constant T_t: I also moves by (dt/T_t)·(u − u_raw)
    (the textbook PI's anti-windup); 0: conditional integration (the freeze rule)."""


@dataclass(frozen=True)
class SmcrGains:
    """SMCr (Camacho & Smith 2000) for an FOPDT model, in percent of span.

    The model is the identified FOPDT (K in level % per output %, which equals
    volts per volt on the 0–5 V spans). The tuning parameters left out (None)
    take the published values: λ1 = (t0 + τ)/(t0·τ), λ0 = λ1²/4,
    K_D = (0.51/|K|)(τ/t0)^0.76, δ = 0.68 + 0.12·|K|·K_D·λ1.
    """

    gain: float = 0.64
    tau_s: float = field(default=35.0, metadata=_POS)
    dead_time_s: float = field(default=4.0, metadata=_POS)
    lambda1: float | None = field(default=None, metadata=_POS)
    """Surface weight on e (1/s)."""
    lambda0: float | None = field(default=None, metadata=_POS)
    """Surface weight on ∫e (1/s²); stable for λ0 <= λ1²/4 (published: equal)."""
    kd: float | None = field(default=None, metadata=_NONNEG)
    """Switching gain K_D (output %)."""
    delta: float | None = field(default=None, metadata=_POS)
    """Smoothing δ of S/(|S| + δ) (level %/s)."""
    derivative_tau_s: float | None = field(default=None, metadata=_POS)
    """This law's derivative filter τ; None: the gain set's ``derivative_tau_s``."""

    def check(self) -> None:
        if self.gain == 0.0 or not math.isfinite(self.gain):
            raise ValueError("smcr.gain must be a non-zero finite number")


@dataclass(frozen=True)
class PredictorModel:
    """The FOPDT model a Smith predictor runs: gain·e^(−dead_time·s)/(tau·s + 1)."""

    gain: float = field(default=0.64, metadata=_POS)
    tau_s: float = field(default=35.0, metadata=_POS)
    dead_time_s: float = field(default=4.0, metadata=_NONNEG)


@dataclass(frozen=True)
class GainSet:
    name: str = ""
    description: str = ""
    provenance: dict[str, Any] = field(default_factory=dict)
    model: LawModel = field(default_factory=LawModel)
    derivative_tau_s: float = field(default=1.0, metadata=_NONNEG)
    ntsmc: NtsmcGains | None = None
    tsmc: TsmcGains | None = None
    smc: SmcGains | None = None
    pid: PidGains | None = None
    smcr: SmcrGains | None = None

    def derivative_tau_for(self, law: str) -> float:
        """The derivative filter τ the law runs with: its own, else the gain set's."""
        own = getattr(getattr(self, law, None), "derivative_tau_s", None)
        return self.derivative_tau_s if own is None else float(own)

    def setpoint_tau_for(self, law: str) -> float:
        """The law's own setpoint filter τ from this gain set (0: none)."""
        return float(getattr(getattr(self, law, None), "setpoint_tau_s", 0.0) or 0.0)

    def for_law(self, law: str) -> Any:
        gains = getattr(self, law, None)
        if gains is None:
            raise ConfigError(f"gain set {self.name!r} has no {law!r} section", key=law)
        return gains


# --- profiles -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class SetpointChange:
    t_s: float = field(default=0.0, metadata=_NONNEG)
    pct: float = field(default=0.0, metadata=_PCT)


@dataclass(frozen=True)
class Disturbance:
    """A measurement offset in the sim: the level the transmitter sees (not the water in
    the tank) is raised by level_pct for duration_s. The paper calls it a level
    disturbance; the profile key is ``disturbances`` (kept so old profiles load)."""

    t_s: float = field(default=0.0, metadata=_NONNEG)
    duration_s: float = field(default=10.0, metadata=_POS)
    level_pct: float = 1.2


@dataclass(frozen=True)
class LoadStep:
    """A load disturbance in the sim: u_v volts added at the pump's input (negative: a
    lost inflow, or an extra outflow) from t_s for duration_s (None: to the end)."""

    t_s: float = field(default=0.0, metadata=_NONNEG)
    duration_s: float | None = field(default=None, metadata=_POS)
    u_v: float = -0.5


FaultKind = Literal[
    "open_wire",
    "over_range",
    "stuck",
    "spike",
    "nan",
    "read_error",
    "write_error",
    "slow_read",
    "pump_failure",
    "disturbance",
    "load",
    "law_error",
    "hang",
]


FAULT_VALUES = {
    "spike": (-math.inf, "volts added to the AI"),
    "slow_read": (0.0, "seconds per read"),
    "disturbance": (-math.inf, "level percent"),
    "load": (-math.inf, "pump volts"),
    "over_range": (0.0, "loop current in mA"),
}
"""Fault kinds that take a value: (lowest allowed value, what it means)."""


@dataclass(frozen=True)
class FaultSpec:
    """A fault injected into the sim at t_s; without duration_s it lasts to the end."""

    kind: FaultKind = "nan"
    t_s: float = field(default=0.0, metadata=_NONNEG)
    duration_s: float | None = field(default=None, metadata=_POS)
    value: float | None = None
    """Kind-specific size: spike volts, slow_read seconds, disturbance (measurement offset)
    percent, load pump volts, over_range mA."""

    def check(self) -> None:
        if self.value is None:
            return
        rule = FAULT_VALUES.get(self.kind)
        if rule is None:
            raise ValueError(f"fault {self.kind} takes no value")
        lowest, what = rule
        if not math.isfinite(self.value) or self.value < lowest:
            raise ValueError(f"fault {self.kind}: the value ({what}) must be >= {lowest:g}")


@dataclass(frozen=True)
class Profile:
    name: str = ""
    description: str = ""
    duration_s: float | None = field(default=None, metadata=_POS)
    setpoints: tuple[SetpointChange, ...] = ()
    disturbances: tuple[Disturbance, ...] = ()
    """Measurement offsets (the paper's "level disturbance")."""
    loads: tuple[LoadStep, ...] = ()
    """Load steps at the pump (volts)."""
    faults: tuple[FaultSpec, ...] = ()
    plant: Plant | None = None
    """Replaces the sim rig's plant for this experiment (e.g. the Eq 31 plant)."""
    setpoint_ramp_pct_per_s: float | None = field(default=None, metadata=_POS)
    """Setpoint changes ramp at this rate (replaces the run config's setting)."""
    setpoint_filter_tau_s: float | None = field(default=None, metadata=_POS)
    """Setpoint changes go through a first-order filter (replaces the run config's)."""

    def check(self) -> None:
        times = [s.t_s for s in self.setpoints]
        if times != sorted(times):
            raise ValueError("setpoints must be in time order")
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


# --- run config ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunConfig:
    controller: LawName = "ntsmc"
    gains: str = "default"
    rig: str = "sim"
    profile: str | None = None
    setpoint_pct: float | None = field(default=None, metadata=_PCT)
    period_s: float = field(default=0.1, metadata={"gt": 0.0, "le": 10.0})
    duration_s: float | None = field(default=None, metadata=_NONNEG)
    speed: str = "1"
    """'1' real time, 'N' N times real time (sim only), 'max' lock-step."""
    setpoint_filter_tau_s: float = field(default=0.0, metadata=_NONNEG)
    """First-order setpoint filter; 0 applies steps as steps."""
    setpoint_ramp_pct_per_s: float = field(default=0.0, metadata=_NONNEG)
    """Setpoint ramp rate; 0 applies steps as steps."""
    predictor: Literal["none", "smith"] = "none"
    """Dead-time compensation in front of the law (SPEC §3): none or a Smith predictor."""
    predictor_model: str | None = None
    """File with a ``predictor:`` FOPDT section (gain, tau_s, dead_time_s), e.g. from
    ``tankctl identify``; default: the rig file's ``predictor:``, else the sim plant's."""
    log_dir: str = "runs"
    log: str | None = None
    queue_capacity: int = field(default=65536, metadata={"ge": 16})
    writer_interval_s: float = field(default=0.02, metadata={"gt": 0.0, "le": 1.0})
    chunk_interval_s: float = field(default=1.0, metadata={"gt": 0.0, "le": 1.0})
    """A sample reaches the file within this much time: the loss bound if killed."""
    max_consecutive_misses: int = field(default=10, metadata={"ge": 1})
    status_interval_s: float = field(default=1.0, metadata=_POS)
    realtime: bool = False
    """SCHED_FIFO, CPU pinning and gc off for the loop thread (where permitted)."""

    def check(self) -> None:
        parse_speed(self.speed)
        if self.setpoint_filter_tau_s > 0 and self.setpoint_ramp_pct_per_s > 0:
            raise ValueError("choose either setpoint_filter_tau_s or setpoint_ramp_pct_per_s")


def parse_speed(text: str) -> float:
    """'max' -> inf (lock-step), else a positive finite factor of real time."""
    if text == "max":
        return math.inf
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"speed must be 1, a factor N or max, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"speed must be 1, a factor N > 0 or max, got {text!r}")
    return value


# --- files --------------------------------------------------------------------------------------


def search_roots() -> list[Path]:
    """Where named files are looked up: $TANKCTL_HOME, the working directory, the checkout."""
    roots = []
    if home := os.environ.get("TANKCTL_HOME"):
        roots.append(Path(home))
    roots.append(Path.cwd())
    roots.append(Path(__file__).resolve().parent.parent)
    return roots


def resolve(name: str, folder: str, what: str) -> Path:
    """A NAME under ``folder`` (``config/gains``, ``hardware`` ...) or a path to a YAML file."""
    if name.endswith((".yaml", ".yml")) or os.sep in name or "/" in name:
        path = Path(name)
        if not path.is_file():
            raise ConfigError(f"{what} file not found", file=name)
        return path
    tried = []
    for root in search_roots():
        path = root / folder / f"{name}.yaml"
        if path.is_file():
            return path
        tried.append(str(path.parent))
    raise ConfigError(f"no {what} named {name!r} (looked in {', '.join(dict.fromkeys(tried))})")


def available(folder: str) -> list[str]:
    names: set[str] = set()
    for root in search_roots():
        names.update(p.stem for p in (root / folder).glob("*.yaml"))
    return sorted(names)


def read_yaml(path: Path) -> Any:
    import yaml

    # libyaml's parser where PyYAML has it (~10x faster: gain sets carry provenance).
    base: type[yaml.SafeLoader] = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

    class StrictLoader(base):  # type: ignore[valid-type,misc]
        pass

    def no_duplicates(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict[Any, Any]:
        seen = set()
        for key_node, _ in node.value:
            key = loader.construct_object(key_node)
            if key in seen:
                raise ConfigError(
                    f"duplicate key {key!r} (line {key_node.start_mark.line + 1})", file=str(path)
                )
            seen.add(key)
        return loader.construct_mapping(node)

    StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, no_duplicates)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read: {exc.strerror}", file=str(path)) from None
    except UnicodeDecodeError:
        raise ConfigError("not a UTF-8 text file", file=str(path)) from None
    try:
        return yaml.load(text, Loader=StrictLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        line = f"line {mark.line + 1}: " if mark is not None else ""
        raise ConfigError(f"{line}invalid YAML ({exc.problem})", file=str(path)) from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"invalid YAML ({exc})", file=str(path)) from None


def load_file(cls: type[typedload.T], path: Path) -> typedload.T:
    return typedload.load(cls, read_yaml(path), file=str(path))


def load_rig(name: str) -> tuple[RigConfig, Path]:
    path = resolve(name, "hardware", "rig")
    return load_file(RigConfig, path), path


def load_gains(name: str) -> tuple[GainSet, Path]:
    path = resolve(name, "config/gains", "gain set")
    gains = load_file(GainSet, path)
    if not gains.name:
        gains = typedload.replace(gains, {"name": path.stem}, source=str(path))
    return gains, path


def load_profile(name: str) -> tuple[Profile, Path]:
    path = resolve(name, "config/profiles", "profile")
    profile = load_file(Profile, path)
    if not profile.name:
        profile = typedload.replace(profile, {"name": path.stem}, source=str(path))
    return profile, path


def load_run_config(path: str | None) -> tuple[RunConfig, Path | None]:
    if path is None:
        for root in search_roots():
            candidate = root / "config" / "run.yaml"
            if candidate.is_file():
                return load_file(RunConfig, candidate), candidate
        return RunConfig(), None
    p = resolve(path, "config", "run config")
    return load_file(RunConfig, p), p
