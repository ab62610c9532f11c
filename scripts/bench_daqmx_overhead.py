"""Python-side cost of one daqmx cycle, without the NI driver.

Measures (best of 5 runs, ns per call) our DaqmxRig read/write over a driver that
returns at once, and our adapter plus nidaqmx's own Python layers with nidaqmx's
C-library interpreter replaced by one that returns at once. The DAQmx C call
itself (the part that talks to the board) is not included: that needs hardware
(see read_us/write_us in a run log). Host steal is printed beside the figures.

    .venv/bin/python scripts/bench_daqmx_overhead.py
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from tankctl.config import load_rig
from tankctl.hal.daqmx.driver import DeviceInfo
from tankctl.hal.daqmx.rig import DaqmxRig


def steal() -> int:
    with open("/proc/stat") as f:
        return int(f.readline().split()[8])


def best_ns(f: Callable[[], Any], n: int = 100_000) -> float:
    best = float("inf")
    for _ in range(5):
        t = time.perf_counter_ns()
        for _ in range(n):
            f()
        best = min(best, (time.perf_counter_ns() - t) / n)
    return best


class _Chan:
    def read(self) -> float:
        return 2.0

    def write(self, v: float) -> None:
        pass

    def close(self) -> None:
        pass


class _InstantDriver:
    def version(self) -> str:
        return "bench"

    def devices(self) -> list[DeviceInfo]:
        return [self.device("Dev1")]

    def device(self, name: str) -> DeviceInfo:
        return DeviceInfo(name, "PCI-6024E", 0, True, 16, 2)

    def open_ai(self, *args: Any) -> _Chan:
        return _Chan()

    def open_ao(self, *args: Any) -> _Chan:
        return _Chan()

    def open_do(self, *args: Any) -> _Chan:
        return _Chan()

    def open_di(self, *args: Any) -> _Chan:
        return _Chan()

    def open_watchdog(self, *args: Any) -> Any:
        from tankctl.hal.daqmx.driver import DaqmxError

        raise DaqmxError(-200662, "no watchdog")


def main() -> None:
    s0 = steal()
    rig = DaqmxRig(load_rig("lab-tank")[0], _InstantDriver())
    rig.open()
    print(f"DaqmxRig.read over an instant driver   {best_ns(lambda: rig.read(0)):7.0f} ns")
    print(f"DaqmxRig.write over an instant driver  {best_ns(lambda: rig.write(2.5)):7.0f} ns")
    assert rig.relay is not None
    print(f"heartbeat edge over an instant driver  {best_ns(rig.relay.edge):7.0f} ns")
    try:
        import nidaqmx
        import nidaqmx.utils
    except ImportError:
        print("nidaqmx not installed: adapter figures skipped")
    else:

        class Instant:
            driver_version = (19, 5, 0)

            def __getattr__(self, name: str) -> Any:
                if name == "create_task":
                    return lambda *a: (object(), True)
                if name == "read_analog_scalar_f64":
                    return lambda *a: 2.0
                return lambda *a: None

        nidaqmx.utils._select_interpreter = lambda *a, **k: Instant()
        from tankctl.hal.daqmx.driver import NidaqmxDriver

        d = NidaqmxDriver()
        ai = d.open_ai("Dev1/ai0", "DIFF", -10.0, 10.0, 0.5)
        ao = d.open_ao("Dev1/ao0", 0.0, 5.0, 0.5)
        print(f"adapter + nidaqmx read (no C call)     {best_ns(ai.read):7.0f} ns")
        print(f"adapter + nidaqmx write (no C call)    {best_ns(lambda: ao.write(2.5)):7.0f} ns")
        do = d.open_do("Dev1/port0/line0", 0.5)
        print(f"adapter + nidaqmx DO write (no C call) {best_ns(lambda: do.write(True)):7.0f} ns")
        ai.close()
        ao.close()
        do.close()
    print(f"host steal during the run: {steal() - s0} jiffies")


if __name__ == "__main__":
    main()
