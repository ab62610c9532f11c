"""tune --from-model's formulas: the PI tunings, the law-model inverse, the time-scaling
rule of the SMC laws (exact, from the law equations), and the gains on plants that
differ from Eq 29, run on the lock-step runtime."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tankctl.analysis.identify import Fopdt, taylor_reduction
from tankctl.analysis.model_gains import from_model, lambda_pi, model_plant, simc_pi, time_scale
from tankctl.analysis.steps import analyze
from tankctl.batch.commissioning import default_gains_name
from tankctl.batch.sim import simulate_batch
from tankctl.config import FopdtPlant, RigConfig, SensorSim, SimHardware, load_gains
from tankctl.runtime.lockstep import sim_plan, simulate

EQ29 = Fopdt(0.64, 35.0, 4.0)


def test_pi_formulas_on_eq29() -> None:
    simc = simc_pi(EQ29)  # τc = θ = 4: Kc = 35/(0.64·8), Ti = min(35, 32) = 32
    assert simc.kp == pytest.approx(35.0 / (0.64 * 8.0))
    assert simc.ki == pytest.approx(simc.kp / 32.0) and simc.kd == 0.0
    lam = lambda_pi(EQ29)  # λ = 12: Kc = 35/(0.64·16), Ti = 35
    assert lam.kp == pytest.approx(35.0 / (0.64 * 16.0))
    assert lam.ki == pytest.approx(lam.kp / 35.0) and lam.kd == 0.0
    with pytest.raises(ValueError, match="dead_time_s"):
        simc_pi(Fopdt(0.64, 35.0, 0.0))


@pytest.mark.parametrize("model", [EQ29, Fopdt(0.85, 25.0, 8.0), Fopdt(0.45, 50.0, 2.0)])
def test_law_model_gives_back_its_plant(model: Fopdt) -> None:
    tau, dead = model_plant(taylor_reduction(model))
    assert (tau, dead) == pytest.approx((model.tau_s, model.dead_time_s), rel=1e-9)


def _quiet_rig() -> RigConfig:
    return RigConfig(hardware=SimHardware(sensor=SensorSim(noise_rms_v=0.0)))


@pytest.mark.parametrize("law", ["ntsmc", "tsmc", "smc"])
def test_time_scaling_rule_is_exact(law: str) -> None:
    """A plant σ = 2 times slower (T and L doubled), sampled σ times slower, with the
    scaled gains, is the nominal loop in a slower clock: the same u sample for sample
    (the rule in tankctl.analysis.model_gains, derived from the law equations)."""
    default = load_gains(default_gains_name())[0]
    base = dataclasses.replace(default, model=taylor_reduction(EQ29))
    if base.ntsmc is not None:  # the formula feeds the model's reference forward in full
        base = dataclasses.replace(
            base, ntsmc=dataclasses.replace(base.ntsmc, reference_weight=1.0)
        )
    slow = Fopdt(0.64, 70.0, 8.0)
    scaled = from_model(base, slow, name="slow", source="test")
    assert time_scale(slow, base) == pytest.approx(2.0)
    assert scaled.model == taylor_reduction(slow)
    runs = []
    for gains, plant, period in (
        (base, FopdtPlant(), 0.1),
        (scaled, FopdtPlant(gain=0.64, tau_s=70.0, dead_time_s=8.0), 0.2),
    ):
        # In the nominal clock: the first step held 300 s (settled, a point of the
        # reference's schedule: held >= 1.5 T), the second's transient over in 150 s
        # (4 T, and no noise on this rig: the tail after it is a constant u).
        res = simulate_batch(law, [gains], [plant], [1], rig=_quiet_rig(),
                             setpoints=[(0.0, 40.0), (300.0 * period * 10, 50.0)],
                             duration_s=450.0 * period * 10, period_s=period)  # fmt: skip
        runs.append(res["u_v"][0])
    assert runs[0].size == runs[1].size
    assert np.max(np.abs(runs[0] - runs[1])) < 1e-9
    assert np.ptp(runs[0]) > 1.0  # a real response, not two idle loops


PLANTS = [
    FopdtPlant(gain=0.45, tau_s=25.0, dead_time_s=8.0),
    FopdtPlant(gain=0.85, tau_s=25.0, dead_time_s=2.0),
    FopdtPlant(gain=0.85, tau_s=50.0, dead_time_s=8.0),
    FopdtPlant(gain=0.45, tau_s=50.0, dead_time_s=2.0),
]


def _judge(law: str, plant: FopdtPlant) -> tuple[float, list[float], list[float]]:
    """(half peak-to-peak of the level over 400–600 s, overshoot % per judged step,
    |final level − target| per step) on the lock-step runtime, paper protocol."""
    gains = from_model(load_gains(default_gains_name())[0],
                       Fopdt(plant.gain, plant.tau_s, plant.dead_time_s),
                       name="m", source="test")  # fmt: skip
    plan = sim_plan(controller=law, gains=gains, profile="paper", plant=plant)
    run = simulate(plan)
    assert run.result.exit_code == 0 and run.result.trips == 0
    s = run.samples
    m = analyze(s, steps=plan.setpoints, disturbances=[(800.0, 10.0)])
    window = (s["t_s"] >= 400.0) & (s["t_s"] < 600.0)
    half_pp = float(np.ptp(s["level_pct"][window])) / 2.0
    judged = m.steps if plant.gain * 5.0 >= 2.5 else m.steps[:1]  # K·5 V reaches 50 %?
    return (
        half_pp,
        [st.overshoot_pct for st in judged],
        [abs(st.final_pct - st.target_pct) for st in judged],
    )


def _id(p: FopdtPlant) -> str:
    return f"K{p.gain}-T{p.tau_s:g}-L{p.dead_time_s:g}"


SMCR_SLOW = pytest.mark.xfail(
    strict=True,
    reason="SMCr's published tuning (lambda0 = lambda1^2/4) is still creeping at the end of "
    "each step's window on K 0.85, T 50, L 8: 0.70 / 0.75 % off the target",
)
CASES = [pytest.param("pid", p, id=f"pid-{_id(p)}") for p in PLANTS] + [
    pytest.param("smcr", p, id=f"smcr-{_id(p)}",
                 marks=[SMCR_SLOW] if (p.gain, p.tau_s, p.dead_time_s) == (0.85, 50.0, 8.0)
                 else [])
    for p in PLANTS
]  # fmt: skip


@pytest.mark.parametrize(("law", "plant"), CASES)
def test_formula_pi_and_smcr_meet_the_commissioning_spec(law: str, plant: FopdtPlant) -> None:
    half_pp, overshoot, steady = _judge(law, plant)
    assert half_pp <= 0.5  # no limit cycle
    assert max(steady) <= 0.5  # steady ±0.5 %
    assert max(overshoot) <= 10.0


@pytest.mark.parametrize("plant", PLANTS, ids=_id)
def test_formula_ntsmc_meets_the_commissioning_spec(plant: FopdtPlant) -> None:
    """The scaled default NTSMC, its reference model the plant's own: no limit cycle,
    steady ±0.5 %, overshoot ≤ 10 % (measured: ≤ 0.6 % on every plant here)."""
    half_pp, overshoot, steady = _judge("ntsmc", plant)
    assert half_pp <= 0.5
    assert max(steady) <= 0.5
    assert max(overshoot) <= 10.0
