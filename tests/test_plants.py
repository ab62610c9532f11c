"""Virtual-tank plant models and the sensor chain (docs/configuration.md, "The virtual tank")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tankctl.analysis.identify import two_point
from tankctl.config import FopdtPlant, SecondOrderPlant, SensorSim, TorricelliPlant
from tankctl.core.units import ma_to_v
from tankctl.hal.sim.plants import Fopdt, SecondOrder, Torricelli, expm, torricelli_constants
from tankctl.hal.sim.sensor import LT_MAX_MA, NOISE_BLOCK, NoiseStream, Quantizer, SensorChain


def fopdt_step(k: float, tau: float, delay: float, u: float, t: float) -> float:
    return 0.0 if t <= delay else k * u * (1.0 - math.exp(-(t - delay) / tau))


@pytest.mark.parametrize("dt_s", [0.1, 0.01, 0.3, 0.07])
def test_fopdt_is_exact_at_the_samples_including_a_fractional_delay(dt_s: float) -> None:
    plant = Fopdt(FopdtPlant(gain=0.64, tau_s=35.0, dead_time_s=4.0), dt_s)
    worst = 0.0
    for n in range(1, round(200 / dt_s)):
        y = plant.step(3.5)
        worst = max(worst, abs(y - fopdt_step(0.64, 35.0, 4.0, 3.5, n * dt_s)))
    assert worst < 1e-9


def test_fopdt_steady_state_needs_3_125_v_at_40_percent() -> None:
    plant = Fopdt(FopdtPlant(), 0.1)
    for _ in range(10_000):
        plant.step(3.125)
    assert plant.level_v == pytest.approx(2.0, abs=1e-9)


def test_fopdt_without_dead_time_responds_in_the_first_sample() -> None:
    plant = Fopdt(FopdtPlant(dead_time_s=0.0), 0.1)
    assert plant.step(1.0) == pytest.approx(0.64 * (1 - math.exp(-0.1 / 35)))


def test_expm_matches_closed_form() -> None:
    m = np.array([[0.0, 1.0], [-2.0, -3.0]])  # eigenvalues -1, -2
    t = 0.7
    expected = np.array(
        [
            [2 * math.exp(-t) - math.exp(-2 * t), math.exp(-t) - math.exp(-2 * t)],
            [-2 * math.exp(-t) + 2 * math.exp(-2 * t), -math.exp(-t) + 2 * math.exp(-2 * t)],
        ]
    )
    assert np.allclose(expm(m * t), expected, atol=1e-12)


def test_second_order_steady_gain_is_c_over_b() -> None:
    cfg = SecondOrderPlant()
    plant = SecondOrder(cfg, 0.1)
    for _ in range(20_000):
        plant.step(1.0)
    assert plant.level_v == pytest.approx(cfg.c / cfg.b, rel=1e-6)


def test_second_order_robust_model_eq32() -> None:
    cfg = SecondOrderPlant(a=0.379, b=0.00785, c=0.00653)
    plant = SecondOrder(cfg, 0.1)
    for _ in range(30_000):
        plant.step(1.0)
    assert plant.level_v == pytest.approx(0.00653 / 0.00785, rel=1e-6)  # ~0.832 as Eq 31


def test_torricelli_identifies_like_the_paper_rig() -> None:
    """A 3.5 V step from empty, fitted with Eq 28, gives back K, T, t_d of Eq 29."""
    dt = 0.1
    plant = Torricelli(TorricelliPlant(), dt)
    t = np.arange(0, 400, dt)
    y = np.array([plant.step(3.5) for _ in t])
    fit = two_point(t + dt, y, 3.5)
    assert y[-1] == pytest.approx(2.24, rel=1e-3)  # 44.8 %
    assert fit.gain == pytest.approx(0.64, rel=0.01)
    assert fit.tau_s == pytest.approx(35.0, rel=0.02)
    assert fit.dead_time_s == pytest.approx(4.0, abs=0.2)


def test_torricelli_needs_3_31_v_at_40_percent_and_grows_with_level() -> None:
    _, k_pump, k_valve, dead = torricelli_constants(TorricelliPlant())
    assert k_valve * math.sqrt(2.0) / k_pump == pytest.approx(3.31, abs=0.01)
    # local gain 2h/u rises with level
    gain_40 = 2 * 2.0 / (k_valve * math.sqrt(2.0))
    gain_60 = 2 * 3.0 / (k_valve * math.sqrt(3.0))
    assert gain_60 > gain_40
    assert dead > 4.0  # the √h shape accounts for part of the apparent dead time


def test_torricelli_clips_at_empty_and_full() -> None:
    plant = Torricelli(TorricelliPlant(initial_level_pct=1.0), 0.1)
    for _ in range(5000):
        plant.step(0.0)
    assert plant.level_v >= 0.0
    full = Torricelli(TorricelliPlant(initial_level_pct=99.0), 0.1)
    for _ in range(20000):
        full.step(5.0 * 10)  # far more inflow than the valve can pass
    assert full.level_v == pytest.approx(5.0)


def test_noise_stream_does_not_depend_on_block_size() -> None:
    stream = NoiseStream(7)
    values = [stream.next() for _ in range(NOISE_BLOCK * 2 + 5)]
    direct = np.random.default_rng(7).standard_normal(NOISE_BLOCK * 2 + 5)
    assert np.array_equal(np.array(values), direct)


def test_quantizer_12_bit_over_pm10_v() -> None:
    q = Quantizer(-10.0, 10.0, 12)
    assert q.lsb_v == pytest.approx(20 / 4096)
    assert q(2.0) == pytest.approx(round((2.0 + 10) / q.lsb_v) * q.lsb_v - 10)
    assert abs(q(1.2345) - 1.2345) <= q.lsb_v / 2 + 1e-12
    assert q(-50.0) == -10.0
    assert q(50.0) == pytest.approx(10.0 - q.lsb_v)
    assert math.isnan(q(math.nan))


def test_sensor_chain_maps_loop_current_and_saturates_like_a_transmitter() -> None:
    chain = SensorChain(SensorSim(noise_rms_v=0.0), seed=1)
    assert chain.ai_volts(chain.transmitter_ma(2.0)) == pytest.approx(2.0, abs=chain.quantize.lsb_v)
    assert chain.transmitter_ma(10.0) == LT_MAX_MA  # a healthy LT stays inside NE43
    assert chain.ai_volts(0.0) == pytest.approx(ma_to_v(0.0), abs=chain.quantize.lsb_v)  # -1.25 V


def test_sensor_noise_has_the_configured_rms() -> None:
    chain = SensorChain(SensorSim(noise_rms_v=0.01, bits=24), seed=3)
    values = np.array([chain.ai_volts(12.0) for _ in range(20_000)])
    assert np.std(values) == pytest.approx(0.01, rel=0.05)
    assert np.mean(values) == pytest.approx(2.5, abs=0.001)
