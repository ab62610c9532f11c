"""SMCr (Camacho & Smith 2000): tuning, units, anti-windup, bumpless, the docs/laws.md check."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tankctl.batch import simulate_batch
from tankctl.batch.metrics import compute, disturbance_starts
from tankctl.config import OutputLimits, SmcrGains, load_gains, load_profile, load_rig
from tankctl.laws import LawInput, make_law
from tankctl.laws.smcr import SmcrTuning

LIMITS = OutputLimits()


def test_published_tuning_from_the_fopdt_model() -> None:
    t = SmcrTuning(SmcrGains(gain=0.64, tau_s=35.0, dead_time_s=4.0))
    assert t.lambda1 == pytest.approx((4 + 35) / (4 * 35))
    assert t.lambda0 == pytest.approx(t.lambda1**2 / 4)
    assert t.kd == pytest.approx(0.51 / 0.64 * (35 / 4) ** 0.76)
    assert t.delta == pytest.approx(0.68 + 0.12 * 0.64 * t.kd * t.lambda1)
    given_ = SmcrTuning(SmcrGains(lambda1=0.5, lambda0=0.01, kd=2.0, delta=1.0))
    assert (given_.lambda1, given_.lambda0, given_.kd, given_.delta) == (0.5, 0.01, 2.0, 1.0)


def test_steady_state_output_is_the_level_over_the_gain_in_percent() -> None:
    # At e = 0, θ̇ = 0 and ∫e = 0: S = 0 and u% = θ%/K, i.e. 40 %/0.64 = 62.5 % = 3.125 V.
    law = make_law("smcr", load_gains("tuned")[0], LIMITS)
    out = law.update(LawInput(2.0, 0.0, 0.0, 2.0, 0.0, 0.1))
    assert out.u_v == pytest.approx(3.125)
    assert out.s == 0.0


def test_integral_does_not_wind_up_in_the_clamp() -> None:
    law = make_law("smcr", load_gains("tuned")[0], LIMITS)
    for _ in range(10_000):
        out = law.update(LawInput(4.0, 0.0, 0.0, 0.0, 0.0, 0.1))
        assert out.u_v == 5.0
    assert law.integral == 0.0  # type: ignore[attr-defined]


@given(
    u_last=st.floats(min_value=0.0, max_value=5.0),
    theta=st.floats(min_value=0.0, max_value=4.5),
    theta_dot=st.floats(min_value=-0.05, max_value=0.05),
)
@settings(max_examples=200, deadline=None)
def test_bumpless_start_reproduces_the_last_output(
    u_last: float, theta: float, theta_dot: float
) -> None:
    law = make_law("smcr", load_gains("tuned")[0], LIMITS)
    x = LawInput(2.0, 0.0, 0.0, theta, theta_dot, 0.1)
    law.initialize(u_last, x)
    out = law.update(x)
    t = law.tuning  # type: ignore[attr-defined]
    free = theta * 20 / t.k + t.p_gain * (2.0 - theta) * 20  # u% without the switching term
    # Inside the reach of the switching term the first output is u_last; outside, its edge.
    lo, hi = (min(max(u, 0.0), 5.0) for u in ((free - t.kd) / 20, (free + t.kd) / 20))
    assert out.u_v == pytest.approx(min(max(u_last, lo), hi), abs=1e-5)


def test_spec_ceo_check_on_the_paper_protocol() -> None:
    """docs/laws.md: K 0.64, τ 35 s, t0 4 s, λ0 = λ1²/4, 100 ms, τ_f 1 s regulates Eq 29 with
    IAE ≈ 54 V·s; on Eq 31 a slow deviation of ±2.7–3.6 % remains."""
    rig = load_rig("sim")[0]
    profile = load_profile("paper")[0]
    robust = load_profile("paper-robust")[0]
    gains = load_gains("tuned")[0]
    assert gains.smcr == SmcrGains(gain=0.64, tau_s=35.0, dead_time_s=4.0)
    assert robust.plant is not None
    res = simulate_batch(
        "smcr", [gains], [rig.hardware.plant, robust.plant], rig=rig, profile=profile
    )
    m = compute(res, disturbance_starts_s=disturbance_starts(profile))
    assert m["iae"][0] == pytest.approx(54.0, abs=1.5)
    assert m["steady_dev_pct"][0] < 0.6
    assert 2.5 < m["steady_dev_pct"][1] < 4.0
    assert np.isfinite(m["ts0_s"][0])


def test_smcr_section_is_optional_and_checked() -> None:
    from tankctl.config import typedload
    from tankctl.core.errors import ConfigError

    gains = load_gains("paper")[0]
    assert gains.smcr is None
    with pytest.raises(ConfigError, match=r"smcr\.gain"):
        typedload.load(type(gains), {"smcr": {"gain": 0.0}})
    with pytest.raises(ConfigError, match="kd"):
        typedload.load(type(gains), {"smcr": {"kd": -1.0}})
    assert dataclasses.replace(SmcrGains(), kd=0.0).kd == 0.0
