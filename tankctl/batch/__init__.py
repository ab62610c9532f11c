"""Vectorized lock-step simulation: many gain sets × plants × noise seeds at once.

The same plant models, sensor chain, clamp, anti-windup, derivative filter,
setpoint path and profile as the scalar runtime (``tankctl.runtime.lockstep``), with
numpy arrays over runs instead of one run at a time; tested to agree with the
scalar runtime to 1e-9 per law. For tuning and sweeps (docs/laws.md allows a
vectorized law form for batch studies; the scalar laws stay the reference).
"""

from tankctl.batch.sim import BatchResult, simulate_batch

__all__ = ["BatchResult", "simulate_batch"]
