"""``tankctl bench``'s heartbeat figure: what the loop thread's one edge per cycle costs.

Measured without the NI driver (none here): the virtual tank's relay model, our DAQmx
heartbeat (``DaqmxRelay.edge``) over a line that returns at once, and that plus
nidaqmx's own Python layer (its C-library interpreter replaced by one that returns at
once; skipped without the ``nidaqmx`` package). The DAQmx C call to the board is not
included: on the rig it shows in ``write_us`` of a run's samples (the edge is inside the
write span of the cycle).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from tankctl.config import DaqmxHeartbeat
from tankctl.hal.daqmx.heartbeat import DaqmxRelay
from tankctl.hal.relay import SimRelay


class _Line:
    def write(self, high: bool) -> None:
        pass

    def read(self) -> bool:
        return True

    def close(self) -> None:
        pass


def _best_us(f: Callable[[], Any], n: int = 50_000) -> float:
    best = float("inf")
    for _ in range(5):
        t = time.perf_counter_ns()
        for _ in range(n):
            f()
        best = min(best, (time.perf_counter_ns() - t) / n)
    return best / 1000.0


def _nidaqmx_edge_us() -> float | None:
    try:
        import nidaqmx
        import nidaqmx.utils
    except ImportError:
        return None

    class Instant:
        driver_version = (19, 5, 0)

        def __getattr__(self, name: str) -> Any:
            if name == "create_task":
                return lambda *a: (object(), True)
            return lambda *a: None

    saved = nidaqmx.utils._select_interpreter
    nidaqmx.utils._select_interpreter = lambda *a, **k: Instant()
    try:
        from tankctl.hal.daqmx.driver import NidaqmxDriver

        do = NidaqmxDriver().open_do("Dev1/port0/line0", 0.5)
        relay = DaqmxRelay(DaqmxHeartbeat(line="Dev1/port0/line0"), do, None)
        try:
            return _best_us(relay.edge, 20_000)
        finally:
            relay.stop()
    finally:
        nidaqmx.utils._select_interpreter = saved


def heartbeat_edge_us() -> dict[str, float | None]:
    """µs per edge (best of 5): sim model, our DAQmx code, plus nidaqmx's Python layer."""
    sim = SimRelay(0.5, time.perf_counter_ns)
    sim.sync(0)
    cfg = DaqmxHeartbeat(line="Dev1/port0/line0")
    ours = DaqmxRelay(cfg, _Line(), None)
    back = DaqmxRelay(replace(cfg, readback_line="Dev1/port0/line1"), _Line(), _Line())
    return {
        "sim": _best_us(sim.edge),
        "daqmx": _best_us(ours.edge),
        "daqmx_readback": _best_us(back.edge),
        "daqmx_nidaqmx": _nidaqmx_edge_us(),
    }


def heartbeat_row(figures: dict[str, float | None]) -> tuple[str, str, str, str]:
    ni = figures.get("daqmx_nidaqmx")
    measured = (
        f"sim {figures['sim']:.2f}; daqmx {figures['daqmx']:.2f} "
        f"(with readback {figures['daqmx_readback']:.2f})"
        + (f"; through nidaqmx's Python layer {ni:.2f}" if ni is not None else "")
    )
    return (
        "heartbeat edge per cycle (µs, no driver C call: on the rig it is in write_us)",
        measured,
        "—",
        "≤ 10 µs Python side",
    )
