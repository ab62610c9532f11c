"""What the array forms of the laws share: the clamp and switching functions over
numpy arrays (one element per run), and parameter arrays stacked from the gains
dataclasses' own fields.

Each law module holds its scalar class and its array class side by side (e.g.
``Smc`` and ``SmcArray`` in tankctl/laws/smc.py); the array class restates the
scalar update expression for expression, so the two agree to rounding (one 1e-9
closed-loop test per element: tests/test_batch.py).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

Array = np.ndarray


class Params:
    """One float array per numeric field of the stacked dataclasses (or plain objects):
    ``Params(gains).h1`` is every run's h1. A field that is None for any run (an
    optional parameter) has no array: the array form resolves it beforehand."""

    def __init__(self, items: Sequence[Any], names: Sequence[str] | None = None):
        if names is None:
            first = items[0]
            names = (
                [f.name for f in dataclasses.fields(first)]
                if dataclasses.is_dataclass(first)
                else list(vars(first))
            )
        for name in names:
            values = [getattr(item, name) for item in items]
            if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
                setattr(self, name, np.array([float(v) for v in values]))

    def __getattr__(self, name: str) -> Array:  # typing only: fields are set in __init__
        raise AttributeError(f"no numeric parameter {name!r}")


def clamp(u_raw: Array, lo: float | Array, hi: float | Array) -> Array:
    """As ``core.units.clamp``: NaN goes to the lower limit."""
    return np.where(u_raw >= hi, hi, np.where(u_raw > lo, u_raw, lo))


def sig(x: Array, power: Array) -> Array:
    """|x|^power·sgn(x), 0 at 0 (``laws.base.sig``)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return np.where(x != 0.0, np.copysign(np.abs(x) ** power, x), 0.0)


def sat(x: Array) -> Array:
    return np.where(x > 1.0, 1.0, np.where(x < -1.0, -1.0, x))


def sgn(x: Array) -> Array:
    return np.where(x > 0.0, 1.0, np.where(x < 0.0, -1.0, 0.0))


def keep_finite(value: Array, fallback: Array) -> Array:
    return np.where(np.isfinite(value), value, fallback)
