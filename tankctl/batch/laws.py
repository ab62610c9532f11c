"""The batch simulator's laws: the array form of each built-in law (beside its scalar
form in ``tankctl.laws``, e.g. ``SmcArray`` in tankctl/laws/smc.py), the NTSMC built
with the reference model's array form (tankctl/laws/reference.py), and a user's law stepped per run.

Parameters are arrays over runs, so every run may have its own gains.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from tankctl.config import LawModel, OutputLimits
from tankctl.laws.ntsmc import NtsmcArray
from tankctl.laws.pid import PidArray
from tankctl.laws.reference import ReferenceArray
from tankctl.laws.smc import SmcArray
from tankctl.laws.smcr import SmcrArray
from tankctl.laws.tsmc import TsmcArray

Array = np.ndarray


def _col(items: Sequence[Any], name: str) -> Array:
    return np.array([float(getattr(item, name)) for item in items])


def ntsmc_array(
    gains: Sequence[Any],
    models: Sequence[LawModel],
    limits: OutputLimits,
    derivative_tau_s: Array | None = None,
) -> NtsmcArray:
    """The NTSMC's array form, with the reference model's for the runs that have one
    (its y_ref filtered with the runs' derivative τ, as the scalar law's)."""
    reference = None
    if any(g.reference_gain > 0.0 for g in gains):
        if derivative_tau_s is None:  # as the scalar law built without the gain set
            derivative_tau_s = np.array([g.derivative_tau_s or 1.0 for g in gains])
        reference = ReferenceArray(gains, limits.u_min_v, limits.u_max_v, derivative_tau_s)
    return NtsmcArray(gains, models, limits, reference)


BatchLaw = SmcArray | TsmcArray | NtsmcArray | PidArray | SmcrArray

BATCH_LAWS: dict[str, type[BatchLaw]] = {
    "smc": SmcArray,
    "tsmc": TsmcArray,
    "ntsmc": NtsmcArray,
    "pid": PidArray,
    "smcr": SmcrArray,
}


class ScalarLaws:
    """The batch form of a law without a vectorised one (a user's law): one scalar law
    per run, stepped in a Python loop. Slower, the same numbers as the runtime's. A law
    that raises gives NaN for that run, which the batch loop trips (0 V) as the runtime
    does."""

    def __init__(self, law: str, gains: Sequence[Any], limits: OutputLimits):
        from tankctl.laws import LawInput, make_law

        self._input = LawInput
        self.laws = [make_law(law, g, limits) for g in gains]

    def update(
        self, r: Array, r_dot: Array, r_ddot: Array, theta: Array, theta_dot: Array, dt: float
    ) -> tuple[Array, Array, Array]:
        n = len(self.laws)
        u, u_raw, s = np.empty(n), np.empty(n), np.empty(n)
        make = self._input
        for i, law in enumerate(self.laws):
            try:
                out = law.update(
                    make(
                        float(r[i]),
                        float(r_dot[i]),
                        float(r_ddot[i]),
                        float(theta[i]),
                        float(theta_dot[i]),
                        dt,
                    )
                )
                u[i], u_raw[i], s[i] = out
            except Exception:
                u[i], u_raw[i], s[i] = 0.0, np.nan, np.nan
        return u, u_raw, s
