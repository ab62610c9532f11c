"""The per-step specification of a setpoint staircase (tankctl/batch/stairs.py): which
operating point models each step, the settling limit T + 6·t_d plus the ramp's travel,
the tuning staircase, and the penalties the search pays beyond the limits. No
simulation: a per-point table written here and metrics made up to the limits."""

from __future__ import annotations

import numpy as np
import pytest

from tankctl.analysis.model_file import ModelFile, OperatingPoint
from tankctl.batch.stairs import (
    SEARCH_MARGIN,
    TAIL_S,
    SpecRow,
    local_point,
    operating_levels,
    render_rows,
    spec_cost,
    staircase_profile,
    step_limits,
)

# sim-real's staircase (docs/commissioning.md): levels in V (0–5 V = 0–100 %).
POINTS = (
    OperatingPoint(0.0, 2.0, 0.0, 0.375, 0.186, 14.4, 8.35),
    OperatingPoint(2.0, 2.75, 0.375, 0.984, 0.813, 25.0, 6.47),
    OperatingPoint(2.75, 3.75, 0.984, 2.25, 1.266, 38.2, 6.51),
    OperatingPoint(3.75, 4.5, 2.25, 3.543, 1.724, 49.5, 6.39),
    OperatingPoint(4.5, 3.25, 3.543, 1.558, 1.598, 39.5, 8.26),
)
MODEL = ModelFile(chosen="fopdt", points=POINTS)


def test_each_step_is_judged_on_the_operating_point_it_ends_in() -> None:
    assert local_point(POINTS, 0.0, 25.0) == 2  # 19.7 → 45 % holds 25 %
    assert local_point(POINTS, 25.0, 35.0) == 2  # up: not the down step 71 → 31 %
    assert local_point(POINTS, 70.0, 35.0) == 4  # down: the down step
    assert local_point(POINTS, 35.0, 55.0) == 3
    assert local_point(POINTS, 0.0, 19.7) == 1  # the step that settled there (19.68 %)
    assert local_point(POINTS, 45.0, 70.9) == 3  # not the down step from 70.86 %
    assert local_point(POINTS, 35.0, 80.0) == 3  # beyond every range: the nearest


def test_the_settling_limit_is_t_plus_six_dead_times_plus_the_ramp() -> None:
    steps = [(0.0, 25.0), (400.0, 35.0), (800.0, 55.0), (1200.0, 70.0)]
    flat = step_limits(MODEL, steps)
    assert [lim.settle_limit_s for lim in flat] == pytest.approx(
        [38.2 + 6 * 6.51, 38.2 + 6 * 6.51, 49.5 + 6 * 6.39, 49.5 + 6 * 6.39]
    )
    ramped = step_limits(MODEL, steps, ramp_v_per_s=0.5)
    # From empty the drive starts at 0 V; 25 % needs about 3 V (between 2.75 and 3.75 V).
    assert 2.9 < ramped[0].travel_s * 0.5 < 3.1
    # 25 → 35 %: the steady outputs between the table's points, about 0.4 V apart.
    assert 0.3 < ramped[1].travel_s * 0.5 < 0.5
    assert ramped[1].settle_limit_s == pytest.approx(flat[1].settle_limit_s + ramped[1].travel_s)


def test_the_tuning_staircase_runs_through_the_operating_levels() -> None:
    assert operating_levels(MODEL) == pytest.approx([19.68, 45.0, 70.86, 31.16])  # 7.5 % out
    profile, limits = staircase_profile(MODEL)
    starts = [s.t_s for s in profile.setpoints]
    assert starts[0] == 0.0
    assert [b - a for a, b in zip(starts, [*starts[1:], profile.duration_s], strict=True)] == [
        round(lim.settle_limit_s + TAIL_S) for lim in limits
    ]
    assert [lim.point for lim in limits] == [1, 2, 3, 4]
    chosen, _ = staircase_profile(MODEL, [25.0, 35.0])
    assert [s.pct for s in chosen.setpoints] == [25.0, 35.0]


def _metrics(ov: float, ts: float, steady: float, cycle: float, n: int) -> dict:  # type: ignore[type-arg]
    m = {"iae_target": np.zeros(1)}
    for i in range(n):
        m |= {f"ov{i}_pct": np.array([ov]), f"ts{i}_s": np.array([ts]),
              f"steady{i}_pct": np.array([steady]), f"cycle{i}_pct": np.array([cycle])}  # fmt: skip
    return m


def test_the_search_pays_only_beyond_its_margin_of_the_limits() -> None:
    limits = step_limits(MODEL, [(0.0, 25.0), (400.0, 35.0)])
    ov, ts = SEARCH_MARGIN * 5.0, SEARCH_MARGIN * 77.26  # the search's aim
    assert limits[0].settle_limit_s == pytest.approx(77.26, abs=0.01)
    assert spec_cost(_metrics(ov, ts - 0.01, 0.5, 0.5, 2), limits)[0] == 0.0
    at_limits = _metrics(5.0, 60.0, 0.5, 0.5, 2)
    assert spec_cost(at_limits, limits)[0] > 0.0  # the rig's limit: the search wants margin
    assert spec_cost(at_limits, limits, margin=1.0)[0] == 0.0
    for bad in (_metrics(2 * ov, 60.0, 0.5, 0.5, 2), _metrics(ov, 2 * ts, 0.5, 0.5, 2),
                _metrics(ov, 60.0, 1.0, 0.5, 2), _metrics(ov, 60.0, 0.5, 1.0, 2)):  # fmt: skip
        assert spec_cost(bad, limits)[0] == pytest.approx(20.0, rel=1e-3)  # 10 per step at twice
    never = _metrics(1.0, float("nan"), 0.1, 0.1, 2)
    assert spec_cost(never, limits)[0] == pytest.approx(22.0)


def test_the_table_says_met_or_not_per_step() -> None:
    (lim,) = step_limits(MODEL, [(0.0, 25.0)])
    ok = SpecRow(lim, 2.0, 70.0, 0.1, 0.3)
    slow = SpecRow(lim, 2.0, 80.0, 0.1, 0.3)
    never = SpecRow(lim, 2.0, float("inf"), 0.1, 0.3)
    assert ok.met and not slow.met and not never.met
    header, *rows = render_rows([ok, slow, never])
    assert "limit s" in header and "Ts s" in header and [r[-1] for r in rows] == ["yes", "NO", "NO"]
    assert rows[0][:5] == ["0→25", "38, 6.5", "2.0", "70", "77"] and rows[2][3] == "never"


def test_the_search_adds_the_penalties_at_full_strength_on_the_judged_plant_only() -> None:
    """``Study`` with per-step limits (what ``tune`` on a staircase model file runs): each
    step's steady error and limit cycle are measured, and the penalties are added to the
    judged plant's cost scaled by the total weight over its own, so they count in full in
    the weighted mean; the other plant pays none."""
    from tankctl.batch.tune import Study, Weights, run_cost
    from tankctl.config import FopdtPlant, load_gains, load_rig

    profile, limits = staircase_profile(MODEL, [20.0, 30.0])
    rig, _ = load_rig("sim")
    base, _ = load_gains("default")
    plants = [("judged", FopdtPlant(gain=0.45)), ("other", FopdtPlant())]
    study = Study("ntsmc", base, plants, [1], rig, profile, plant_weights=[1.0, 3.0],
                  spec=limits, spec_plants=(0,))  # fmt: skip
    cost, m = study.evaluate([base])
    assert {"steady0_pct", "steady1_pct", "cycle0_pct", "cycle1_pct"} <= set(m)
    flat = {k: v.reshape(-1) for k, v in m.items()}  # runs: plant-major
    own = run_cost(flat, Weights(), float(profile.duration_s or 0.0))
    spec = spec_cost(flat, limits)
    assert spec[0] > 0.0  # K 0.45 is far from the table's model: a step misses its limits
    expected = (1.0 * (own[0] + 4.0 * spec[0]) + 3.0 * own[1]) / 4.0
    assert cost[0] == pytest.approx(expected)
