"""The simulated level-transmitter chain: level → 4–20 mA → I/V → AI volts (docs/units.md).

Noise is drawn in blocks from a seeded numpy generator, so the same seed gives
the same sequence whatever the block size (tested), and the batch simulator can
draw the identical stream.
"""

from __future__ import annotations

import numpy as np

from tankctl.config import SensorSim
from tankctl.core.units import LOOP_LOW_MA, MA_PER_V, V_PER_MA, ma_to_v, v_to_ma

# NE43 measuring range of a healthy transmitter: it saturates here, it does not fail.
LT_MIN_MA = 3.8
LT_MAX_MA = 20.5

NOISE_BLOCK = 4096


class NoiseStream:
    def __init__(self, seed: int):
        self._rng = np.random.default_rng(seed)
        self._block: list[float] = []
        self._i = 0

    def next(self) -> float:
        if self._i >= len(self._block):
            self._block = self._rng.standard_normal(NOISE_BLOCK).tolist()
            self._i = 0
        value = self._block[self._i]
        self._i += 1
        return value


class Quantizer:
    """An ADC of ``bits`` over [min_v, max_v]: codes 0 .. 2^bits − 1."""

    def __init__(self, min_v: float, max_v: float, bits: int):
        self.min_v = min_v
        self.lsb_v = (max_v - min_v) / (1 << bits)
        self.top = (1 << bits) - 1

    def __call__(self, v: float) -> float:
        if v != v:  # NaN passes through: a failed conversion
            return v
        code = int((v - self.min_v) / self.lsb_v + 0.5) if v > self.min_v else 0
        code = code if code < self.top else self.top
        return self.min_v + code * self.lsb_v


class SensorChain:
    def __init__(self, cfg: SensorSim, seed: int):
        self.cfg = cfg
        self.noise = NoiseStream(seed)
        self.quantize = Quantizer(cfg.ai_min_v, cfg.ai_max_v, cfg.bits)

    def transmitter_ma(self, level_v: float) -> float:
        ma = v_to_ma(level_v)
        return LT_MIN_MA if ma < LT_MIN_MA else (LT_MAX_MA if ma > LT_MAX_MA else ma)

    def ai_volts(self, current_ma: float) -> float:
        """I/V converter, offset, noise and the ADC."""
        v = ma_to_v(current_ma) + self.cfg.offset_v
        if self.cfg.noise_rms_v > 0.0:
            v += self.cfg.noise_rms_v * self.noise.next()
        return self.quantize(v)


def noise_matrix(seeds: list[int], n_cycles: int) -> np.ndarray:
    """Standard normal draws per (cycle, seed): each seed's NoiseStream, one per read."""
    out = np.empty((n_cycles, len(seeds)))
    for j, seed in enumerate(seeds):
        out[:, j] = np.random.default_rng(seed).standard_normal(n_cycles)
    return out


class SensorChainArray:
    """``SensorChain`` over arrays of runs (the batch simulator's): the same arithmetic,
    run i drawing the noise of seed ``seeds[seed_index[i]]``."""

    def __init__(self, cfg: SensorSim, seeds: list[int], seed_index: np.ndarray, n_cycles: int):
        self.cfg = cfg
        self.noise = noise_matrix(seeds, n_cycles) if cfg.noise_rms_v > 0.0 else None
        self.seed_index = seed_index
        self.lsb_v = (cfg.ai_max_v - cfg.ai_min_v) / (1 << cfg.bits)
        self.top = float((1 << cfg.bits) - 1)

    def ai_volts(self, level_v: np.ndarray, k: int) -> np.ndarray:
        """Transmitter (clipped to its range), I/V, offset, noise of cycle k, the ADC."""
        cfg = self.cfg
        ma = LOOP_LOW_MA + level_v * MA_PER_V
        ma = np.where(ma < LT_MIN_MA, LT_MIN_MA, np.where(ma > LT_MAX_MA, LT_MAX_MA, ma))
        v = (ma - LOOP_LOW_MA) * V_PER_MA + cfg.offset_v
        if self.noise is not None:
            v = v + cfg.noise_rms_v * self.noise[k, self.seed_index]
        code = np.where(v > cfg.ai_min_v, np.floor((v - cfg.ai_min_v) / self.lsb_v + 0.5), 0.0)
        out: np.ndarray = cfg.ai_min_v + np.minimum(code, self.top) * self.lsb_v
        return out
