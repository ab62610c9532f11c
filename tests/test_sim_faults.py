"""The virtual tank's fault injection: between fault windows the sim skips every fault
check (a fast path); it must give exactly the readings of checking every fault at
every cycle, for any schedule."""

from __future__ import annotations

import math

from hypothesis import example, given, settings
from hypothesis import strategies as st

from tankctl.config import Disturbance, FaultSpec, RigConfig
from tankctl.hal import Reading
from tankctl.hal.sim.faults import FaultSet
from tankctl.hal.sim.rig import SimRig

PERIOD_S = 0.1
PERIOD_NS = 100_000_000
CYCLES = 400

# Kinds that change what a read returns (read_error included; the write-side and
# pump kinds have their own checks, untouched by the read fast path).
READ_KINDS = ["open_wire", "over_range", "stuck", "spike", "nan", "read_error", "slow_read"]


class CheckedEveryCycle(FaultSet):
    """The reference: every fault checked at every cycle, as before the fast path."""

    def quiet_until(self, t_s: float) -> float:
        return t_s  # "a fault may be live now": the sim takes its fault path


def _key(r: Reading) -> tuple[object, ...]:
    return tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in r)


windows = st.lists(
    st.tuples(
        st.sampled_from(READ_KINDS),
        st.integers(0, CYCLES),  # start, in cycles (and a fraction of one below)
        st.sampled_from([0.0, 0.05, 0.1]),
        st.one_of(st.none(), st.integers(1, 60)),  # duration in cycles, None: to the end
    ),
    max_size=4,
)
bumps = st.lists(st.tuples(st.integers(0, CYCLES), st.integers(1, 60)), max_size=2)


@settings(max_examples=60, deadline=None)
@given(windows, bumps, st.integers(0, 2**16))
# A second stuck fault after a quiet gap freezes the value of its own start, not the first's.
@example([("stuck", 50, 0.0, 30), ("stuck", 150, 0.0, 30)], [], 1)
@example([("spike", 10, 0.05, 5), ("slow_read", 12, 0.0, None)], [(5, 20)], 2)
def test_the_fast_path_reads_what_checking_every_cycle_reads(
    specs: list[tuple[str, int, float, int | None]], dist: list[tuple[int, int]], seed: int
) -> None:
    faults = [
        FaultSpec(kind, n * PERIOD_S + frac, None if d is None else d * PERIOD_S)  # type: ignore[arg-type]
        for kind, n, frac, d in specs
    ]
    disturbances = [Disturbance(n * PERIOD_S, d * PERIOD_S, 5.0) for n, d in dist]
    spent: tuple[list[int], list[int]] = ([], [])
    rigs = [
        SimRig(
            RigConfig(),
            PERIOD_S,
            faults=cls(faults, disturbances),
            seed=seed,
            spend=spent[i].append,
        )
        for i, cls in enumerate((FaultSet, CheckedEveryCycle))
    ]
    for rig in rigs:
        rig.open()
    for k in range(CYCLES):
        fast, checked = (rig.read(k * PERIOD_NS) for rig in rigs)
        assert _key(fast) == _key(checked), (k, fast, checked)
        u_v = 2.0 + 2.0 * math.sin(k / 17.0)
        for rig in rigs:
            rig.write(u_v)
    assert spent[0] == spent[1]  # slow reads spent the same time at the same cycles


def test_no_faults_means_no_checks() -> None:
    rig = SimRig(RigConfig(), PERIOD_S)
    rig.open()
    assert rig._quiet_until_s == math.inf
    rig.read(0)
    assert FaultSet().quiet_until(5.0) == math.inf


def test_quiet_until() -> None:
    faults = FaultSet([FaultSpec("spike", 10.0, 5.0), FaultSpec("nan", 30.0)])
    assert faults.quiet_until(0.0) == 10.0
    assert faults.quiet_until(12.0) == 12.0  # live
    assert faults.quiet_until(15.0) == 30.0  # the spike ended at 15 s
    assert faults.quiet_until(31.0) == 31.0  # nan lasts to the end


def test_the_fault_kinds_are_one_list() -> None:
    """``--fault`` and a profile's ``faults:`` both check against core.names.FAULT_KINDS, and
    every kind has a help line and is known to the sim's fault set."""
    from tankctl.config import FaultSpec
    from tankctl.core.names import FAULT_HELP, FAULT_KINDS, FAULT_VALUES
    from tankctl.hal.sim.faults import FaultSet

    assert tuple(FAULT_HELP) == FAULT_KINDS
    assert set(FAULT_VALUES) <= set(FAULT_KINDS)
    for kind in FAULT_KINDS:
        faults = FaultSet([FaultSpec(kind=kind, t_s=1.0)])
        assert faults.active(kind, 2.0) is not None
