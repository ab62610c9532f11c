"""Bumpless start where the clamp leaves the integral free: it starts near 0, not deep
in the law's saturation (which would take minutes of integration to undo)."""

from __future__ import annotations

import pytest

from tankctl.config import OutputLimits, load_gains
from tankctl.laws import LawInput, make_law
from tankctl.runtime.lockstep import sim_plan
from tankctl.runtime.loop import Command

LIMITS = OutputLimits()


@pytest.mark.parametrize("law_name", ["ntsmc", "smcr"])
def test_unreachable_last_output_starts_the_integral_at_zero(law_name: str) -> None:
    law = make_law(law_name, load_gains("tuned")[0], LIMITS)
    x = LawInput(2.0, 0.0, 0.0, 0.9, 0.0, 0.1)  # 1.1 V below the setpoint: u pinned at 5 V
    law.initialize(0.0, x)  # the pump was off in MANUAL
    assert law.integral == 0.0  # type: ignore[attr-defined]
    assert law.update(x).u_v == 5.0


@pytest.mark.parametrize("law_name", ["ntsmc", "smcr"])
def test_a_reachable_output_inside_the_limits_is_still_matched(law_name: str) -> None:
    law = make_law(law_name, load_gains("tuned")[0], LIMITS)
    x = LawInput(2.0, 0.0, 0.0, 1.995, 0.0, 0.1)
    law.initialize(3.0, x)
    assert law.update(x).u_v == pytest.approx(3.0, abs=1e-6)


@pytest.mark.parametrize("law_name", ["ntsmc", "smcr", "pid"])
def test_manual_at_zero_then_auto_recovers_the_setpoint(law_name: str) -> None:
    from tankctl.runtime.assembly import build_runtime
    from tankctl.runtime.clock import VirtualClock
    from tankctl.runtime.loop import Commands

    class Timed(Commands):
        def __init__(self) -> None:
            super().__init__()
            self.runtime: object = None
            self.done: set[str] = set()

        def _due(self) -> list[Command]:
            t = self.runtime.t_s  # type: ignore[attr-defined]
            out = []
            if t >= 300 and "m" not in self.done:
                self.done.add("m")
                out.append(Command("manual", 0.0))
            if t >= 330 and "a" not in self.done:
                self.done.add("a")
                out.append(Command("auto"))
            return out

        def empty(self) -> bool:
            t = self.runtime.t_s  # type: ignore[attr-defined]
            return not ((t >= 300 and "m" not in self.done) or (t >= 330 and "a" not in self.done))

        def drain(self, limit: int | None = None) -> list[Command]:
            return self._due()

    commands = Timed()
    plan = sim_plan(controller=law_name, setpoint_pct=40.0, duration_s=600.0)
    runtime, _ = build_runtime(plan, clock=VirtualClock(), commands=commands)
    commands.runtime = runtime
    runtime.publisher.kept = []
    runtime.run()
    rows = runtime.publisher.kept
    level = {round(r[0], 1): r[3] for r in rows}
    assert level[329.0] < 35.0  # the pump was off for 30 s
    tail = [r[3] for r in rows if r[0] >= 500.0]
    assert max(abs(v - 40.0) for v in tail) < 1.0
