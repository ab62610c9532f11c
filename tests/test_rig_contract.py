"""One contract for the ``Rig`` protocol, run on every backend.

- ``sim``: the virtual tank, faults injected at known times;
- ``daqmx-fake``: the real ``DaqmxRig`` over a fake driver (``tests/fake_daqmx.py``);
- ``daqmx-hw``: the real ``DaqmxRig`` over NI-DAQmx and a real or NI MAX simulated
  device (opt-in: ``pytest --hardware``; rig file from ``$TANKCTL_HW_RIG``, default
  ``lab-tank``). On hardware nothing can be injected and the AO cannot be read back,
  so the checks that need either are skipped there with that reason, and the output checks
  compare what the rig last handed the driver (``written_v``) instead of a read-back.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from typing import Any

import pytest
from fake_daqmx import FakeDriver, daq_error

from tankctl.config import (
    DaqmxHardware,
    FaultSpec,
    FopdtPlant,
    RigConfig,
    Scaling,
    SensorSim,
    SimHardware,
    load_rig,
)
from tankctl.core.errors import EXIT_FAULT, EXIT_OK
from tankctl.core.units import NE43_HIGH_V, NE43_LOW_V, ma_to_v
from tankctl.hal import Reading, Rig, Status
from tankctl.hal.sim.faults import FaultSet
from tankctl.hal.sim.rig import SimRig
from tankctl.runtime.clock import VirtualClock

SCALING = Scaling(gain=1.02, offset_v=0.01)
PERIOD_S = 0.1


class SimHarness:
    name = "sim"
    injects = True

    def __init__(self) -> None:
        cfg = RigConfig(
            hardware=SimHardware(
                plant=FopdtPlant(initial_level_pct=40.0), sensor=SensorSim(noise_rms_v=0.0)
            ),
            scaling=SCALING,
        )
        faults = FaultSet(
            [
                FaultSpec("read_error", 100.0, 10.0),
                FaultSpec("open_wire", 200.0, 10.0),
                FaultSpec("over_range", 300.0, 10.0, 22.0),
            ]
        )
        self.cfg = cfg
        self.rig = SimRig(cfg, PERIOD_S, faults=faults)

    def preload_output(self, u_v: float) -> None:
        self.rig.u_v = u_v  # what the pump held before this program

    def pump_v(self) -> float:
        return self.rig.u_v

    def written_v(self) -> float:
        return self.rig.u_v

    def read(self, case: str) -> Reading:
        t_s = {"ok": 1.0, "read_error": 105.0, "open_wire": 205.0, "over_range": 305.0}[case]
        return self.rig.read(round(t_s * 1e9))

    def released(self) -> bool:
        return not self.rig.is_open

    def break_reads_at(self, t_s: float) -> FaultSet:
        return FaultSet([FaultSpec("read_error", t_s)])


class DaqmxFakeHarness:
    name = "daqmx-fake"
    injects = True

    def __init__(self) -> None:
        from tankctl.hal.daqmx.rig import DaqmxRig

        self.driver = FakeDriver(
            plant=FopdtPlant(initial_level_pct=40.0), period_s=PERIOD_S, sensor=SensorSim(0.0)
        )
        self.cfg = RigConfig(name="fake", hardware=DaqmxHardware(), scaling=SCALING)
        self.rig = DaqmxRig(self.cfg, self.driver)

    def preload_output(self, u_v: float) -> None:
        self.driver.ao_v = u_v  # an E Series AO keeps the last voltage of a dead process

    def pump_v(self) -> float:
        return self.driver.ao_v

    def written_v(self) -> float:
        return self.rig.u_v

    def read(self, case: str) -> Reading:
        d = self.driver
        if case == "read_error":
            d.fail["ai.read"] = daq_error(-200045)
        elif case == "open_wire":
            d.ai_override_v = ma_to_v(0.0)
        elif case == "over_range":
            d.ai_override_v = ma_to_v(22.0)
        try:
            return self.rig.read(0)
        finally:
            d.fail.pop("ai.read", None)
            d.ai_override_v = None

    def released(self) -> bool:
        return bool(self.driver.open_tasks) and all(t.closed for t in self.driver.open_tasks)


class DaqmxHardwareHarness:
    name = "daqmx-hw"
    injects = False

    def __init__(self) -> None:
        from tankctl.hal.daqmx.driver import load_driver
        from tankctl.hal.daqmx.rig import DaqmxRig

        self.cfg = load_rig(os.environ.get("TANKCTL_HW_RIG", "lab-tank"))[0]
        self.rig = DaqmxRig(self.cfg, load_driver())

    def read(self, case: str) -> Reading:
        assert case == "ok"
        return self.rig.read(0)

    def written_v(self) -> float:
        return float(self.rig.u_v)

    def released(self) -> bool:
        return not self.rig.is_open


Harness = Any


@pytest.fixture(params=["sim", "daqmx-fake", pytest.param("daqmx-hw", marks=pytest.mark.hardware)])
def h(request: pytest.FixtureRequest) -> Iterator[Harness]:
    harness = {"sim": SimHarness, "daqmx-fake": DaqmxFakeHarness, "daqmx-hw": DaqmxHardwareHarness}[
        request.param
    ]()
    yield harness
    harness.rig.safe()
    harness.rig.close()


def needs_injection(h: Harness) -> None:
    if not h.injects:
        pytest.skip("needs fault injection or AO read-back, impossible on a real device")


def test_open_drives_the_output_to_zero(h: Harness) -> None:
    if h.injects:
        h.preload_output(3.2)
    h.rig.open()
    if h.injects:
        assert h.pump_v() == 0.0
    assert h.rig.description


def test_read_returns_a_scaled_reading_with_a_status(h: Harness) -> None:
    h.rig.open()
    r = h.read("ok")
    assert isinstance(r, Reading)
    assert isinstance(r.status, Status)
    assert math.isfinite(r.ai_raw_v)
    s = h.cfg.scaling
    assert r.level_v == pytest.approx(s.gain * (r.ai_raw_v - s.offset_v), abs=1e-12)
    if h.injects:  # the plant starts at 40 %: 2 V of span
        assert r.status == Status.OK
        assert r.ai_raw_v == pytest.approx(2.0, abs=0.1)


@pytest.mark.parametrize(
    ("u_v", "expected_v"),
    [(2.5, 2.5), (7.0, 5.0), (-2.0, 0.0), (math.nan, 0.0), (math.inf, 5.0), (-math.inf, 0.0)],
)
def test_write_clamps_to_the_output_limits(h: Harness, u_v: float, expected_v: float) -> None:
    h.rig.open()
    h.rig.write(u_v)
    # Every backend records what it handed the output; where the AO can be read back the
    # pump must hold exactly that.
    assert h.written_v() == expected_v
    if h.injects:
        assert h.pump_v() == expected_v


def test_safe_drives_zero_after_any_output(h: Harness) -> None:
    h.rig.open()
    h.rig.write(1.0 if not h.injects else 4.0)
    h.rig.safe()
    assert h.written_v() == 0.0
    if h.injects:
        assert h.pump_v() == 0.0


def test_close_after_safe_releases_the_rig_at_zero(h: Harness) -> None:
    h.rig.open()
    h.rig.write(1.0)
    h.rig.safe()
    h.rig.close()
    assert h.released()
    if h.injects:
        assert h.pump_v() == 0.0
    h.rig.safe()  # harmless after close
    h.rig.close()


def test_a_failed_read_is_a_read_error_and_safe_still_works(h: Harness) -> None:
    needs_injection(h)
    h.rig.open()
    h.rig.write(3.0)
    r = h.read("read_error")
    assert r.status == Status.READ_ERROR
    assert r.message and "\n" not in r.message
    assert math.isnan(r.ai_raw_v) and math.isnan(r.level_v)
    h.rig.safe()
    assert h.pump_v() == 0.0
    assert h.read("ok").status == Status.OK  # the rig reads again once the fault is gone


def test_ne43_statuses(h: Harness) -> None:
    needs_injection(h)
    h.rig.open()
    assert h.read("ok").status == Status.OK
    broken = h.read("open_wire")
    assert broken.status == Status.SENSOR_FAULT
    assert broken.ai_raw_v < NE43_LOW_V
    assert broken.ai_raw_v == pytest.approx(ma_to_v(0.0), abs=0.01)
    over = h.read("over_range")
    assert over.status == Status.SENSOR_FAULT
    assert over.ai_raw_v > NE43_HIGH_V


# --- the same runtime over each backend ---------------------------------------------------


def run_loop(h: Harness, duration_s: float, *, rig: Rig | None = None) -> Any:
    from tankctl.runtime.assembly import build_runtime
    from tankctl.runtime.lockstep import sim_plan

    plan = sim_plan(rig=h.cfg, setpoint_pct=40.0, duration_s=duration_s, period_s=PERIOD_S)
    runtime, _ = build_runtime(plan, clock=VirtualClock(), rig=rig or h.rig)
    runtime.publisher.kept = []
    result = runtime.run()
    return runtime, result


def test_closed_loop_holds_the_level_and_ends_at_zero(h: Harness) -> None:
    needs_injection(h)
    runtime, result = run_loop(h, 30.0)
    assert result.exit_code == EXIT_OK, result.reason
    samples = runtime.publisher.kept
    assert len(samples) == 301
    levels = [s[3] for s in samples]
    assert all(30.0 < x < 50.0 for x in levels)
    assert max(s[6] for s in samples) > 3.0  # the law drove the pump through the backend
    assert all(math.isfinite(s[15]) and math.isfinite(s[17]) for s in samples)  # read/write µs
    assert h.pump_v() == 0.0 and h.released()


def test_a_read_failure_mid_run_is_fatal_at_zero(h: Harness) -> None:
    needs_injection(h)
    if isinstance(h, SimHarness):
        h.rig.faults = h.break_reads_at(5.0)
    else:
        reads = {"n": 0}
        inner = h.driver.sample_ai

        def failing() -> float:
            reads["n"] += 1
            if reads["n"] > 50:
                raise daq_error(-200045)
            return inner()

        h.driver.sample_ai = failing  # type: ignore[method-assign]
    runtime, result = run_loop(h, 30.0)
    assert result.exit_code == EXIT_FAULT
    assert "read error" in result.reason
    assert result.samples == 50
    assert h.pump_v() == 0.0 and h.released()
    events = [f"{e.kind}: {e.message}" for e in runtime.publisher.recent_events]
    assert any(e.startswith("fault: read error") for e in events), events
    assert "output 0 V" in events[-1]


def test_both_backends_give_the_same_samples_for_the_same_plant() -> None:
    """Same plant, no noise: the sim and the daqmx backend (over the fake) scale, classify
    and close the loop identically, sample for sample."""
    sim, daq = SimHarness(), DaqmxFakeHarness()
    sim_runtime, sim_result = run_loop(sim, 20.0)
    daq_runtime, daq_result = run_loop(daq, 20.0)
    assert sim_result.exit_code == daq_result.exit_code == EXIT_OK

    def physics(runtime: Any) -> list[tuple[Any, ...]]:
        return [s[:13] for s in runtime.publisher.kept]  # everything but the timings

    assert physics(sim_runtime) == physics(daq_runtime)
