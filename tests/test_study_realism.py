"""tankctl study realism: the 36-plant grid, reachability, and the shipped default on the
quick subset (structure and the physics it must show)."""

from __future__ import annotations

import pytest

from tankctl.batch.commissioning import default_gains_name
from tankctl.cli import main as cli
from tankctl.config import ActuatorSim, FopdtPlant, TorricelliPlant, load_gains, load_rig
from tankctl.experiments.realism import (
    LIMIT_CYCLE_PCT,
    STEPS_PCT,
    RealismStudy,
    grid,
    markdown,
    run_controller,
    steady_input_v,
)
from tankctl.experiments.robustness import controllers


def test_the_grid() -> None:
    plants = grid()
    assert len(plants) == 36 and len({p.grid.key for p in plants}) == 36
    assert {(p.grid.plant.model, p.drive.dead_zone_v, p.drive.ramp_v_per_s, p.noise_v)
            for p in plants} == {
        (m, dz, rp, nz) for m in ("fopdt", "torricelli") for dz in (0.0, 0.5, 1.0)
        for rp in (0.0, 0.5, 0.25) for nz in (0.002, 0.005)
    }  # fmt: skip
    quick = grid(quick=True)
    assert len(quick) == 4 and {p.grid.key for p in quick} <= {p.grid.key for p in plants}


def test_reachability() -> None:
    # FOPDT K 0.64: 5 V holds 64 %, so 70 % is beyond the pump; 55 % needs 55/20/0.64 V.
    fopdt, none = FopdtPlant(), ActuatorSim()
    assert steady_input_v(fopdt, none, 70.0) == float("inf")
    assert steady_input_v(fopdt, none, 55.0) == pytest.approx(2.75 / 0.64)
    # A 1 V dead zone maps 0..5 V onto 1..5 V: the same flow needs more command.
    dz = ActuatorSim(dead_zone_v=1.0)
    assert steady_input_v(fopdt, dz, 25.0) == pytest.approx(1.0 + 1.25 / 0.64 * 4.0 / 5.0)
    # The √h tank (gain rising with level) reaches 70 % within 5 V.
    assert steady_input_v(TorricelliPlant(), dz, 70.0) < 5.0


def test_default_on_the_quick_subset() -> None:
    """The shipped default: no limit cycle over ±0.5 %, every step judged where the pump
    reaches it (the dead-zone plants included), 70 % unreachable only on the FOPDT tank,
    and the √h tank's 25 → 35 % step overshooting (the known failure, docs/commissioning.md)."""
    default = load_gains(default_gains_name())[0]
    ntsmc = controllers(default)[0]
    s = run_controller(ntsmc, grid(quick=True), rig=load_rig("sim")[0])
    assert len(s.plants) == 4
    for p in s.plants:
        assert len(p.overshoot_pct) == len(p.settling_s) == len(STEPS_PCT)
        assert p.limit_cycle_pct <= LIMIT_CYCLE_PCT and not p.limit_cycle
        assert p.steady_pct < 0.5  # settled where reachable
        assert p.reachable == [True, True, True, p.model == "torricelli"]
        for ok, ov, ts in zip(p.reachable, p.overshoot_pct, p.settling_s, strict=True):
            assert (ov is not None) == ok and (ts is not None) == ok  # settles every step
    dead = [p for p in s.plants if p.dead_zone_v == 1.0]
    assert len(dead) == 2 and all(p.ramp_v_per_s == 0.25 for p in dead)
    tanks = [p for p in s.plants if p.model == "torricelli"]
    assert all((p.overshoot_pct[1] or 0.0) > 8.0 for p in tanks)
    d = s.summary()
    assert d["limit_cycles"] == 0 and d["step4"]["judged"] == 2 and d["step1"]["judged"] == 4
    md = markdown(RealismStudy([s], {}, 0.0))
    assert "unreachable" in md and ntsmc.label in md


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["study", "realism", "--profile", "paper"], "--profile"),
        (["study", "robustness", "--quick"], "--quick"),
    ],
)
def test_bad_input_is_one_line(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
