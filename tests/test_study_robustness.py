"""tankctl study robustness: the 44-plant grid and the command's refusals (the study's
run, its judging rules and one plant against the scalar runtime: tests/test_doc_tables.py)."""

from __future__ import annotations

import pytest

from tankctl.cli import main as cli
from tankctl.config import FopdtPlant, TorricelliPlant
from tankctl.experiments.robustness import grid, reach_v


def test_the_grid() -> None:
    plants = grid()
    assert len(plants) == 44 and len({p.key for p in plants}) == 44
    fopdt = [p for p in plants if isinstance(p.plant, FopdtPlant)]
    tanks = [p for p in plants if isinstance(p.plant, TorricelliPlant)]
    assert len(fopdt) == 36 and len(tanks) == 8
    assert {(p.plant.gain, p.plant.tau_s, p.plant.dead_time_s) for p in fopdt} == {
        (k, t, d) for k in (0.45, 0.64, 0.85) for t in (25.0, 35.0, 50.0) for d in (2, 4, 6, 8)
    }
    assert all(p.plant.step_v == 3.5 for p in tanks)  # type: ignore[union-attr]
    # K·5 V: 2.25 V = 45 % on the weak FOPDT, more than 50 % on the √h tank of K 0.45
    # (its gain rises with level: calibrated at the 3.5 V step).
    assert reach_v(FopdtPlant(gain=0.45), 5.0) == pytest.approx(2.25)
    weak_tank = next(p for p in tanks if p.key == "sqrt-h K0.45 T35 L4")
    assert reach_v(weak_tank.plant, 5.0) > 2.5
    assert reach_v(weak_tank.plant, 3.5) == pytest.approx(0.45 * 3.5)


# The study itself (the command's JSON and files, one plant against the scalar runtime, the
# docs' table) runs once, in tests/test_doc_tables.py: 44 plants × 3 controllers is 25 s
# of CPU, and a two-plant study costs as much (the √h tanks' integration, per cycle).


def test_study_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    for argv, needle in (
        (["--laws", "xyz"], "--laws 'xyz'"),
        (["--gains", "paper", "--laws", "pid"], "no pid section"),
        (["--model", "nope"], "no model named 'nope'"),
        # The docs quote the defaults: another option with --write-docs is refused.
        (["--write-docs", "--seed", "2"], "--write-docs: the docs quote the defaults; drop --seed"),
        (["--write-docs", "--profile", "paper-robust"], "drop --profile"),
        (["--write-docs", "--laws", "smc"], "has no table of `tankctl study robustness --laws smc"),
    ):
        assert cli.main(["study", "robustness", *argv]) == 2
        err = capsys.readouterr().err
        assert needle in err and len(err.strip().splitlines()) == 1, err
