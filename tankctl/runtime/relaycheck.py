"""``tankctl check --heartbeat``: does the watchdog relay K1 pick up on the heartbeat and
drop when it stops (hardware/wiring.md "How to test the relay")?

1. Toggle the heartbeat line once per period for a few timeouts: K1 must pick up
   (read on ``readback_line``, or the operator confirms what they saw).
2. Stop with the line left *high*, as a dead PC can leave it: K1 must drop within its
   timeout, since it is the edges, not a level, that hold it (read back and timed, or
   confirmed by the operator).

The pump stays at 0 V throughout (the check never drives the AO here). A failure is one
line; the caller exits 1.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from tankctl.core.units import s_to_ns
from tankctl.hal.relay import HeartbeatRelay
from tankctl.runtime.clock import Clock

DROP_MARGIN_S = 0.1
"""Beyond its timeout, K1 may take this long to release (coil and contact times)."""


@dataclass(frozen=True)
class RelayCheck:
    ok: bool
    line: str
    """What was seen, one line (the failure, or the pick-up and drop)."""
    drop_s: float | None = None
    """Measured time from the last edge to the drop (readback only)."""


def hold_time_s(relay: HeartbeatRelay) -> float:
    return max(2.0, 4 * relay.timeout_s)


def check_relay(
    relay: HeartbeatRelay,
    clock: Clock,
    period_s: float,
    ask: Callable[[str], bool],
    say: Callable[[str], None],
) -> RelayCheck:
    """Run the two steps on ``clock``; ``ask`` puts a yes/no question to the operator
    (used only without a readback)."""
    period_ns = s_to_ns(period_s)
    timeout_s = relay.timeout_s
    hold_s = hold_time_s(relay)
    steps = max(2, round(hold_s / period_s))
    steps += steps % 2 == 0  # an odd number of edges from low: the line ends high
    say(
        f"  heartbeat 1/2: toggling {relay.name} every {period_s:g} s for {hold_s:g} s: "
        "watch K1 pick up (pump enable on)"
    )
    relay.rearm()  # K1 starts dropped (a static line holds nothing): the first edge picks it up
    t0 = clock.now_ns()
    for k in range(steps):
        clock.sleep_until(t0 + k * period_ns)
        if not relay.edge():
            return RelayCheck(False, f"heartbeat: {relay.drop_detail()}")
    last_edge_ns = clock.now_ns()
    held = relay.readback()
    if held is False:
        return RelayCheck(
            False,
            f"heartbeat: K1 did not pick up: its readback reads 0 after {hold_s:g} s of "
            "heartbeat (check the driver stage, K1's supply and the readback wiring)",
        )
    if held is None and not ask(f"  Did K1 pick up (pump enable on) during those {hold_s:g} s?"):
        return RelayCheck(
            False,
            "heartbeat: K1 did not pick up on the heartbeat (operator): check the driver "
            "stage and K1's supply (hardware/wiring.md)",
        )
    say(f"  heartbeat 2/2: stopped with the line left high: K1 must drop within {timeout_s:g} s")
    limit_ns = last_edge_ns + s_to_ns(timeout_s + DROP_MARGIN_S)
    if held is None:
        clock.sleep_until(limit_ns + s_to_ns(0.5))
        if not ask(f"  Did K1 drop (pump enable off) within about {timeout_s:g} s?"):
            return RelayCheck(
                False,
                "heartbeat: K1 did not drop when the heartbeat stopped (operator): it must be "
                "held by the edges, not the level (hardware/wiring.md)",
            )
        return RelayCheck(True, f"heartbeat: K1 picked up and dropped (operator; {relay.name})")
    poll_ns = min(period_ns, s_to_ns(0.01))
    t = last_edge_ns
    while t <= limit_ns:
        t += poll_ns
        clock.sleep_until(t)
        if not relay.readback():
            drop_s = (clock.now_ns() - last_edge_ns) / 1e9
            return RelayCheck(
                True,
                f"heartbeat: K1 picked up, and dropped {drop_s:.3f} s after the last edge "
                f"(timeout {timeout_s:g} s)",
                drop_s,
            )
    return RelayCheck(
        False,
        f"heartbeat: K1 still held {timeout_s + DROP_MARGIN_S:g} s after the last edge "
        f"(timeout {timeout_s:g} s): it follows the level, not the edges, or its timeout is "
        "longer than the rig file says",
    )
