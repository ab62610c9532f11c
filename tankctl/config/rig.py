"""The rig file (``hardware/NAME.yaml``): backend, plant (sim), sensor chain,
scaling and calibration, output limits, alarms, sensor validation."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from tankctl.config.gains import PredictorModel
from tankctl.core.bounds import (
    DEAD,
    GAIN,
    HOLD_S,
    MAX_SEED,
    PERCENT,
    RATE,
    TAU,
    VOLTS,
)
from tankctl.core.units import NE43_HIGH_V, ma_to_v
from tankctl.laws.base import OutputLimits

__all__ = [
    "ActuatorSim",
    "Alarms",
    "DaqmxHardware",
    "DaqmxHeartbeat",
    "FopdtPlant",
    "Hardware",
    "HeartbeatRelay",
    "OutputLimits",
    "Plant",
    "RigConfig",
    "Scaling",
    "SecondOrderPlant",
    "SensorSim",
    "SimHardware",
    "SimHeartbeat",
    "TorricelliPlant",
    "Validation",
]


@dataclass(frozen=True)
class FopdtPlant:
    """Eq 29: G(s) = gain·e^(−dead_time·s)/(tau·s + 1), level volts per pump volt."""

    model: Literal["fopdt"] = "fopdt"
    gain: float = field(default=0.64, metadata=GAIN)
    tau_s: float = field(default=35.0, metadata=TAU)
    dead_time_s: float = field(default=4.0, metadata=DEAD)
    initial_level_pct: float = field(default=0.0, metadata=PERCENT)


@dataclass(frozen=True)
class SecondOrderPlant:
    """Eq 30/32: θ'' = −a·θ' − b·θ + c·u (the Taylor reduction the laws are built on)."""

    model: Literal["second_order"] = "second_order"
    a: float = field(default=0.2744, metadata={"ge": 0.0, "le": 1e3})
    b: float = field(default=0.0061, metadata={"gt": 0.0, "le": 1e3})
    c: float = field(default=0.0049, metadata={"gt": 0.0, "le": 1e3})
    initial_level_pct: float = field(default=0.0, metadata=PERCENT)


@dataclass(frozen=True)
class TorricelliPlant:
    """Nonlinear tank area·dh/dt = k_pump·u(t − L) − k_valve·√h, h in volts of span.

    Its physical constants are derived so that a ``step_v`` step from empty, fitted
    with the two-point method (Eq 28), gives back the identified gain, time constant
    and dead time (docs/configuration.md): see
    ``tankctl.hal.sim.plants.torricelli_constants``.
    """

    model: Literal["torricelli"] = "torricelli"
    identified_gain: float = field(default=0.64, metadata=GAIN)
    identified_tau_s: float = field(default=35.0, metadata=TAU)
    identified_dead_time_s: float = field(default=4.0, metadata=DEAD)
    step_v: float = field(default=3.5, metadata={"gt": 0.0, "le": 5.0})
    initial_level_pct: float = field(default=0.0, metadata=PERCENT)


Plant = FopdtPlant | SecondOrderPlant | TorricelliPlant


@dataclass(frozen=True)
class SensorSim:
    """The simulated level-transmitter chain: 4–20 mA → I/V → AI (docs/units.md)."""

    noise_rms_v: float = field(default=0.002, metadata={"ge": 0.0, "le": 10.0})
    offset_v: float = field(default=0.0, metadata=VOLTS)
    ai_min_v: float = field(default=-10.0, metadata=VOLTS)
    ai_max_v: float = field(default=10.0, metadata=VOLTS)
    bits: int = field(default=12, metadata={"ge": 1, "le": 24})
    latency_s: float = field(default=0.0, metadata={"ge": 0.0, "le": 10.0})

    def check(self) -> None:
        if self.ai_min_v >= self.ai_max_v:
            raise ValueError("sensor.ai_min_v must be below sensor.ai_max_v")


RELAY_TIMEOUT = {"gt": 0.0, "le": 10.0}

HEARTBEAT_PERIODS = 3
"""The relay's timeout must be at least this many sample periods: one late or missed
cycle (an edge gap of two periods plus jitter) never drops it (checked by the run plan,
which knows the period; hardware/wiring.md)."""


@dataclass(frozen=True)
class SimHeartbeat:
    """The virtual tank's watchdog relay: without a heartbeat edge for ``timeout_s`` of run
    time it drops, and the pump gets no power whatever the AO says, until re-armed."""

    timeout_s: float = field(default=0.5, metadata=RELAY_TIMEOUT)


@dataclass(frozen=True)
class DaqmxHeartbeat:
    """The heartbeat line that holds the watchdog relay K1 in the VFD enable
    (hardware/wiring.md): toggled once per cycle by the loop thread, software-timed."""

    line: str = ""
    """Digital output line, e.g. ``Dev1/port0/line0`` (P0.0 on the BNC-2120)."""
    mode: Literal["required", "auto", "off"] = "required"
    """required: refuse to run without the line; auto: use it if it opens, else say so
    once; off: do not drive it."""
    timeout_s: float = field(default=0.5, metadata=RELAY_TIMEOUT)
    """The relay's timeout as built (the watchdog module's setting), at least
    ``HEARTBEAT_PERIODS`` sample periods."""
    readback_line: str = ""
    """Optional digital input wired to K1's auxiliary NO contact: reads 1 while K1 holds.
    Without it tankctl toggles the line but cannot see the relay."""

    def check(self) -> None:
        if self.mode != "off" and not self.line.strip():
            raise ValueError(
                "hardware.heartbeat.line must name the digital line that holds the relay "
                "(e.g. Dev1/port0/line0), or set mode: off"
            )
        for key, value in (("line", self.line), ("readback_line", self.readback_line)):
            if value and "/" not in value:
                raise ValueError(
                    f"hardware.heartbeat.{key} {value!r} must be a physical line "
                    "DEVICE/portP/lineL, e.g. Dev1/port0/line0"
                )
        if self.readback_line and self.readback_line == self.line:
            raise ValueError("hardware.heartbeat.readback_line must not be the heartbeat line")


HeartbeatRelay = SimHeartbeat | DaqmxHeartbeat


def heartbeat_period_refusal(relay: HeartbeatRelay | None, period_s: float) -> str | None:
    """Why ``relay``'s timeout does not fit the sample period (None: it fits)."""
    if relay is None or (isinstance(relay, DaqmxHeartbeat) and relay.mode == "off"):
        return None
    least_s = HEARTBEAT_PERIODS * period_s
    if relay.timeout_s < least_s - 1e-12:
        return (
            f"hardware.heartbeat.timeout_s {relay.timeout_s:g} s is shorter than "
            f"{HEARTBEAT_PERIODS} periods ({least_s:g} s at --period {period_s:g}): one late "
            "cycle would drop the relay; use a longer relay timeout or a shorter period"
        )
    return None


@dataclass(frozen=True)
class ActuatorSim:
    """The simulated pump drive between the analog output and the inflow
    (``tankctl.hal.sim.actuator``): a VFD that slews its applied voltage and a pump with a
    dead zone. Both 0: the command is the inflow (the paper's plant)."""

    dead_zone_v: float = field(default=0.0, metadata={"ge": 0.0, "lt": 5.0})
    """No flow below this applied voltage; above it the flow rises linearly to the same
    full scale: effective = full_scale·(u − dz)/(full_scale − dz)."""
    ramp_v_per_s: float = field(default=0.0, metadata=RATE)
    """The drive's applied voltage moves toward the command at most this fast; 0: at once."""
    full_scale_v: float = field(default=5.0, metadata={"gt": 0.0, "le": 100.0})
    """The applied voltage at which the flow is the same with and without the dead zone."""

    def check(self) -> None:
        if self.dead_zone_v >= self.full_scale_v:
            raise ValueError("actuator.dead_zone_v must be below actuator.full_scale_v")

    @property
    def is_ideal(self) -> bool:
        return self.dead_zone_v == 0.0 and self.ramp_v_per_s == 0.0


@dataclass(frozen=True)
class SimHardware:
    backend: Literal["sim"] = "sim"
    plant: Plant = field(default_factory=FopdtPlant)
    sensor: SensorSim = field(default_factory=SensorSim)
    actuator: ActuatorSim = field(default_factory=ActuatorSim)
    seed: int = field(default=1, metadata={"ge": 0, "le": MAX_SEED})
    heartbeat: SimHeartbeat | None = None
    """The modelled watchdog relay (None: the pump always has power)."""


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
    heartbeat: DaqmxHeartbeat | None = None
    """The heartbeat line of the watchdog relay (None: not driven)."""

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

    gain: float = field(default=1.0, metadata={"gt": 0.0, "le": 1e3})
    offset_v: float = field(default=0.0, metadata=VOLTS)


@dataclass(frozen=True)
class Alarms:
    """Level alarms (percent). HH trips the pump; setpoints above H are refused."""

    hh_pct: float = field(default=90.0, metadata=PERCENT)
    h_pct: float = field(default=80.0, metadata=PERCENT)
    l_pct: float = field(default=5.0, metadata=PERCENT)
    ll_pct: float = field(default=2.0, metadata=PERCENT)
    deadband_pct: float = field(default=1.0, metadata=PERCENT)
    delay_s: float = field(default=2.0, metadata=HOLD_S)

    def check(self) -> None:
        if not self.ll_pct <= self.l_pct < self.h_pct <= self.hh_pct:
            raise ValueError("alarms must satisfy ll_pct <= l_pct < h_pct <= hh_pct")


@dataclass(frozen=True)
class Validation:
    """Sensor validation (NAMUR NE43) and loop-health trips."""

    persistence_s: float = field(default=0.5, metadata=HOLD_S)
    """An NE43 fault (below 3.6 mA, above 21 mA) trips once it lasts this long."""
    stuck_s: float = field(default=0.0, metadata=HOLD_S)
    """A reading that does not change for this long is a fault; 0 turns it off."""
    no_response_s: float = field(default=20.0, metadata=HOLD_S)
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
