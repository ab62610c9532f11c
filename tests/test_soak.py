"""Soak: 6 h of simulated time in lock-step (``--speed max``) with random faults and an
operator who acknowledges trips and puts the loop back in AUTO; setpoints and laws
change now and then. No unhandled exception, the output always finite and in range,
every trip recovered, the log finished and complete, memory flat.

About 216 000 cycles at 10 Hz: seconds of CPU. ``TANKCTL_SOAK_HOURS`` changes the
length; ``TANKCTL_SOAK_REPORT=path`` writes the figures as JSON.
"""

from __future__ import annotations

import dataclasses
import gc
import json
import math
import os
import random
import time
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader

from tankctl.config import LAWS, FaultSpec, load_rig
from tankctl.hal import Reading
from tankctl.hal.sim.rig import SimRig
from tankctl.runtime.assembly import build_runtime, make_rig
from tankctl.runtime.clock import VirtualClock
from tankctl.runtime.lockstep import sim_plan
from tankctl.runtime.loop import Command, Commands, Mode, Runtime

HOURS = float(os.environ.get("TANKCTL_SOAK_HOURS", "6"))
SEED = 6


def random_faults(rng: random.Random, end_s: float) -> list[FaultSpec]:
    """A fault every 5–15 min, of every recoverable kind, with random size and length."""
    plan: dict[str, tuple[tuple[float, float], Any]] = {
        "open_wire": ((1.0, 60.0), None),
        "over_range": ((1.0, 60.0), lambda: rng.uniform(21.5, 25.0)),
        "nan": ((0.1, 30.0), None),
        "spike": ((0.1, 1.0), lambda: rng.choice([-3.0, 1.0, 2.0, 4.0])),
        "stuck": ((2.0, 60.0), None),
        "disturbance": ((5.0, 60.0), lambda: rng.uniform(1.0, 50.0)),
        "law_error": ((0.1, 10.0), None),
        "slow_read": ((0.5, 5.0), lambda: rng.uniform(0.12, 0.4)),
        "pump_failure": ((30.0, 120.0), None),
    }
    faults = []
    t = 300.0
    while t < end_s - 900.0:
        kind = rng.choice(sorted(plan))
        (lo, hi), value = plan[kind]
        faults.append(
            FaultSpec(
                kind=kind,  # type: ignore[arg-type]
                t_s=round(t, 1),
                duration_s=round(rng.uniform(lo, hi), 1),
                value=None if value is None else value(),
            )
        )
        t += rng.uniform(300.0, 900.0)
    return faults


def rss_kib() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


class Operator(Commands):
    """Acknowledges a trip every 10 s until it is accepted, then AUTO 5 s later; a new
    setpoint every ~20 min and another law every ~45 min; samples memory at 1 h and
    at the end (inside the run, where the loop's working set lives)."""

    def __init__(self, rng: random.Random, end_s: float):
        super().__init__()
        self.rng = rng
        self.end_s = end_s
        self.runtime: Runtime | None = None
        self.next_ack = 0.0
        self.next_auto = math.inf
        self.next_setpoint = 1200.0
        self.next_law = 2700.0
        self.memory: dict[str, tuple[int, int]] = {}
        self.counts: Counter[str] = Counter()
        self._next_due = 0.0

    def empty(self) -> bool:
        assert self.runtime is not None
        return self.runtime.t_s < self._next_due and self.runtime.mode != Mode.TRIPPED

    def drain(self, limit: int | None = None) -> list[Command]:
        rt = self.runtime
        assert rt is not None
        t = rt.t_s
        out = []
        if rt.mode == Mode.TRIPPED:
            if t >= self.next_ack:
                out.append(Command("ack", source="soak"))
                self.counts["ack"] += 1
                self.next_ack = t + 10.0
                self.next_auto = t + 5.0
        elif rt.mode == Mode.MANUAL and t >= self.next_auto:
            out.append(Command("auto", source="soak"))
            self.counts["auto"] += 1
            self.next_auto = math.inf
        if t >= self.next_setpoint:
            out.append(Command("setpoint", round(self.rng.uniform(20.0, 75.0), 1), "soak"))
            self.counts["setpoint"] += 1
            self.next_setpoint = t + self.rng.uniform(900.0, 1500.0)
        if t >= self.next_law:
            out.append(Command("controller", self.rng.choice(LAWS), "soak"))
            self.counts["controller"] += 1
            self.next_law = t + self.rng.uniform(2000.0, 3400.0)
        for name, at in (("1h", 3600.0), ("end", self.end_s - 1.0)):
            if name not in self.memory and t >= at:
                gc.collect()
                self.memory[name] = (rss_kib(), len(gc.get_objects()))
        self._next_due = min(self.next_setpoint, self.next_law, self.next_auto, 3600.0)
        if "1h" in self.memory:
            self._next_due = min(self.next_setpoint, self.next_law, self.next_auto, self.end_s - 1)
        return out


class Bounds:
    """Over the sim rig: the range of every output written, without keeping them."""

    def __init__(self, inner: SimRig):
        self.inner = inner
        self.backend = inner.backend
        self.description = inner.description
        self.lo = math.inf
        self.hi = -math.inf
        self.finite = True

    def open(self) -> None:
        self.inner.open()

    def read(self, t_ns: int) -> Reading:
        return self.inner.read(t_ns)

    def write(self, u_v: float) -> None:
        self.finite = self.finite and math.isfinite(u_v)
        self.lo = min(self.lo, u_v)
        self.hi = max(self.hi, u_v)
        self.inner.write(u_v)

    def safe(self) -> None:
        self.inner.safe()

    def close(self) -> None:
        self.inner.close()


@pytest.mark.slow
def test_soak_six_hours_with_random_faults_and_recoveries(tmp_path: Path) -> None:
    end_s = HOURS * 3600.0
    rng = random.Random(SEED)
    faults = random_faults(rng, end_s)
    rig, _ = load_rig("sim")
    rig = dataclasses.replace(rig, validation=dataclasses.replace(rig.validation, stuck_s=5.0))
    plan = sim_plan(setpoint_pct=40.0, duration_s=end_s, faults=faults, rig=rig)
    plan.log_path = tmp_path / "soak.mcap"
    clock = VirtualClock()
    inner = make_rig(plan, clock)
    assert isinstance(inner, SimRig)
    probe = Bounds(inner)
    operator = Operator(rng, end_s)
    runtime, _ = build_runtime(plan, clock=clock, commands=operator, rig=probe)
    operator.runtime = runtime

    wall = time.perf_counter()
    cpu = time.process_time()
    result = runtime.run()
    wall = time.perf_counter() - wall
    cpu = time.process_time() - cpu

    assert result.reason == "finished" and result.exit_code == 0, result.reason
    assert probe.finite and probe.lo >= 0.0 and probe.hi <= 5.0
    with open(plan.log_path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        counts = {
            summary.channels[c].topic: n
            for c, n in summary.statistics.channel_message_counts.items()
        }
        events = [json.loads(m.data) for _, _, m in reader.iter_messages(["/tank/event"])]
    assert counts["/tank/sample"] == result.samples
    assert result.samples + result.misses == round(end_s / 0.1) + 1  # every deadline accounted
    modes = [e["details"]["new"] for e in events if e["kind"] == "mode"]
    trips = modes.count("TRIPPED")
    assert trips == result.trips >= 10  # the faults did trip the pump, many times
    last_trip = max(i for i, m in enumerate(modes) if m == "TRIPPED")
    assert "AUTO" in modes[last_trip:] and modes[-2:] == ["AUTO", "STOPPED"]  # all recovered
    assert not [e for e in events if "traceback" in e["details"]]  # no unexpected exception
    rss_1h, objects_1h = operator.memory["1h"]
    rss_end, objects_end = operator.memory["end"]
    figures = {
        "simulated_h": HOURS,
        "cycles": result.samples,
        "misses": result.misses,
        "wall_s": round(wall, 2),
        "cpu_s": round(cpu, 2),
        "us_per_cycle": round(wall / result.samples * 1e6, 1),
        "faults": dict(Counter(f.kind for f in faults)),
        "trips": trips,
        "operator": dict(operator.counts),
        "events": len(events),
        "log_mb": round(plan.log_path.stat().st_size / 1e6, 1),
        "rss_kib_1h": rss_1h,
        "rss_kib_end": rss_end,
        "gc_objects_1h": objects_1h,
        "gc_objects_end": objects_end,
    }
    if path := os.environ.get("TANKCTL_SOAK_REPORT"):
        Path(path).write_text(json.dumps(figures, indent=1) + "\n")
    # flat: the last 5 h add no Python objects and no resident memory to speak of
    assert objects_end - objects_1h < 2000, figures
    assert rss_end - rss_1h < 8 * 1024, figures
