"""The virtual tank: a plant model behind the same ``Rig`` protocol as the hardware.

The plant advances in whole sample periods up to the deadline it is read at,
with the last written output held between writes (the pump holds its command),
so a skipped deadline is simulated as the longer hold it really is.

With ``output_register`` the analog output also lives in a file outside this
process (``tankctl.hal.sim.register``), like a DAQ's AO register: it keeps its last
value if the process dies, and the supervisor can drive it to 0 V afterwards.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from tankctl.config import Plant, RigConfig, SimHardware
from tankctl.core.errors import WriteError
from tankctl.core.units import SPAN_V, pct_to_v, s_to_ns
from tankctl.hal import Reading, Status
from tankctl.hal.relay import SimRelay
from tankctl.hal.scaling import to_reading
from tankctl.hal.sim.actuator import Actuator
from tankctl.hal.sim.faults import FaultSet
from tankctl.hal.sim.plants import PlantModel, make_plant, outflow_factor_at
from tankctl.hal.sim.register import LOOP, OutputRegister
from tankctl.hal.sim.relayfile import RelayFile, relay_path
from tankctl.hal.sim.sensor import SensorChain


def _no_spend(ns: int) -> None:
    pass


def _hang_forever() -> None:
    """A driver call that never returns. Signal handlers still run (sleep resumes after
    them, as a C call would), so only the supervisor's watchdog or a second Ctrl-C
    (KeyboardInterrupt) ends it."""
    while True:
        time.sleep(3600.0)


class SimRig:
    backend = "sim"

    def __init__(
        self,
        rig: RigConfig,
        period_s: float,
        *,
        plant: Plant | None = None,
        faults: FaultSet | None = None,
        spend: Callable[[int], None] = _no_spend,
        seed: int | None = None,
        output_register: Path | None = None,
        valves: Sequence[tuple[float, float]] = (),
        clock: Callable[[], int] | None = None,
        speed: float = 1.0,
    ):
        hw = rig.hardware
        assert isinstance(hw, SimHardware)
        self.rig = rig
        self.hw = hw
        self.plant_cfg = plant or hw.plant
        self.period_s = period_s
        self.period_ns = s_to_ns(period_s)
        self.faults = faults or FaultSet()
        # Once: the per-cycle checks below look only for kinds this run has.
        self._pump_faults = "pump_failure" in self.faults.kinds
        self._write_faults = "write_error" in self.faults.kinds
        self._load_faults = "load" in self.faults.kinds
        self.spend = spend
        self.seed = hw.seed if seed is None else seed
        self.description = f"SIMULATED TANK ({self.plant_cfg.model})"
        self.plant: PlantModel | None = None
        self.actuator: Actuator | None = None
        """The pump drive (dead zone, VFD ramp); None when the rig has neither."""
        self.valves = tuple(sorted(valves))
        """Hand-valve changes (t_s, outflow factor) of the profile."""
        self._outflow_factor = 1.0
        self.sensor = SensorChain(hw.sensor, self.seed)
        self.u_v = 0.0
        """The output the pump holds now."""
        self.writes = 0
        self._n = 0
        self._t_s = 0.0
        self._stuck_v: float | None = None
        self._quiet_until_s = math.inf
        """Reads before this time need no fault checks (none is live until then); set by
        ``open``."""
        self._last_ai_v = 0.0
        self.is_open = False
        self._latency_ns = s_to_ns(hw.sensor.latency_s)
        self.register_path = output_register
        self._register: OutputRegister | None = None
        self._clock = clock
        """The run's clock (``now_ns``): it dates the relay's heartbeat edges."""
        self.relay: SimRelay | None = None
        """The modelled watchdog relay (``hardware.heartbeat``), made fresh by ``open``."""
        self._speed = speed
        """Run time per wall time: the relay file's timeout is in wall time."""
        self._relay_file: RelayFile | None = None

    def open(self) -> None:
        self.plant = make_plant(self.plant_cfg, self.period_s)
        self.actuator = (
            None if self.hw.actuator.is_ideal else Actuator(self.hw.actuator, self.period_s)
        )
        self._outflow_factor = 1.0
        self._n = 0
        # A new run re-arms the relay.
        hb = self.hw.heartbeat
        self.relay = None
        if hb is not None:
            mirror = None
            if self.register_path is not None:
                wall_ns = round(hb.timeout_s / self._speed * 1e9) if self._speed < math.inf else 0
                self._relay_file = RelayFile.create(relay_path(self.register_path), wall_ns)
                mirror = self._relay_file.edge
            self.relay = SimRelay(hb.timeout_s, self._clock, mirror)
        self._quiet_until_s = -math.inf if self.faults else math.inf
        if self.register_path is not None:
            path = self.register_path
            self._register = (
                OutputRegister.attach(path) if path.exists() else OutputRegister.create(path)
            )
        self.is_open = True
        self.safe()

    @property
    def true_level_v(self) -> float:
        assert self.plant is not None
        level = self.plant.level_v
        bump = self.faults.active("disturbance", self._t_s)
        if bump is not None:
            level = min(level + pct_to_v(bump), SPAN_V)
        return level

    def read(self, t_ns: int) -> Reading:
        plant = self.plant
        assert plant is not None, "read before open"
        target = t_ns // self.period_ns
        pump_faults, load_faults = self._pump_faults, self._load_faults
        actuator, valves, relay = self.actuator, self.valves, self.relay
        while self._n < target:
            self._n += 1
            t_s = self._n * self.period_s
            if valves:
                factor = outflow_factor_at(valves, t_s)
                if factor != self._outflow_factor:
                    self._outflow_factor = factor
                    plant.set_outflow_factor(factor)
            u_plant_v = self.u_v if actuator is None else actuator.step(self.u_v)
            pump_down = pump_faults and self.faults.active("pump_failure", t_s) is not None
            if relay is not None and not relay.powered((self._n - 1) * self.period_ns):
                pump_down = True  # the relay cut the pump's enable, whatever the AO holds
            if pump_down:
                u_plant_v = 0.0
            if load_faults:
                # A load adds at the plant's input (lost inflow or extra outflow): it is
                # not clamped to the pump's range.
                u_plant_v += self.faults.active("load", t_s) or 0.0
            plant.step(u_plant_v)
        self._t_s = t_s = target * self.period_s
        if relay is not None:
            relay.sync(target * self.period_ns)
        if self._latency_ns:
            self.spend(self._latency_ns)
        if t_s >= self._quiet_until_s:  # never without faults
            quiet_until_s = self.faults.quiet_until(t_s)
            if quiet_until_s <= t_s:
                return self._faulty_read(t_s)
            # No fault live until then: the fast path below gives what _faulty_read would.
            self._quiet_until_s = quiet_until_s
            self._stuck_v = None
        sensor = self.sensor
        ai_v = sensor.ai_volts(sensor.transmitter_ma(plant.level_v))
        self._last_ai_v = ai_v
        return to_reading(ai_v, self.rig.scaling)

    def _faulty_read(self, t_s: float) -> Reading:
        faults = self.faults
        if faults.active("hang", t_s) is not None:
            _hang_forever()
        slow = faults.active("slow_read", t_s)
        if slow is not None:
            self.spend(s_to_ns(slow))
        if faults.active("read_error", t_s) is not None:
            return Reading(math.nan, math.nan, Status.READ_ERROR, "simulated read error")
        current_ma = self.sensor.transmitter_ma(self.true_level_v)
        if faults.active("open_wire", t_s) is not None:
            current_ma = 0.0
        over = faults.active("over_range", t_s)
        if over is not None:
            current_ma = over
        ai_v = self.sensor.ai_volts(current_ma)
        spike = faults.active("spike", t_s)
        if spike is not None:
            ai_v += spike
        if faults.active("stuck", t_s) is not None:
            if self._stuck_v is None:
                self._stuck_v = self._last_ai_v
            ai_v = self._stuck_v
        else:
            self._stuck_v = None
        if faults.active("nan", t_s) is not None:
            ai_v = math.nan
        self._last_ai_v = ai_v
        return to_reading(ai_v, self.rig.scaling)

    def write(self, u_v: float) -> None:
        if self._write_faults and self.faults.active("write_error", self._t_s) is not None:
            raise WriteError("simulated write error")
        out = self.rig.output
        # The backend clamps again: nothing outside the limits reaches the pump.
        self.u_v = (
            out.u_max_v if u_v >= out.u_max_v else (u_v if u_v > out.u_min_v else out.u_min_v)
        )
        self.writes += 1
        if self._register is not None:
            self._register.store(self.u_v, LOOP)

    def safe(self) -> None:
        self.u_v = 0.0
        self.writes += 1
        if self._register is not None:
            self._register.store(0.0, LOOP)

    def close(self) -> None:
        self.is_open = False
        if self.relay is not None:
            self.relay.stop()
        if self._relay_file is not None:
            self._relay_file.close()
            self._relay_file = None
        if self._register is not None:
            self._register.close()
            self._register = None
