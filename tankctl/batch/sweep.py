"""Grids of gains × plants × noise seeds on the batch simulator, in chunks.

A chunk is a plain, picklable job (law, gain sets, plants, seeds, rig, profile,
period) that returns metric rows, so it runs the same in this process, in a
local process pool, or on a Dask distributed worker.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from tankctl.batch.metrics import compute, disturbance_starts
from tankctl.batch.sim import simulate_batch
from tankctl.config import GainSet, Plant, Profile, RigConfig
from tankctl.core.errors import UsageError

Row = dict[str, Any]


@dataclass(frozen=True)
class Chunk:
    law: str
    gains: tuple[GainSet, ...]
    grid_values: tuple[dict[str, float], ...]
    """The grid point of each gain set (for the rows)."""
    plants: tuple[tuple[str, Plant], ...]
    seeds: tuple[int, ...]
    rig: RigConfig
    profile: Profile
    period_s: float
    first_index: int


def parse_grid(items: Sequence[str]) -> dict[str, list[float]]:
    """``NAME=v1,v2,...`` or ``NAME=lo:hi:n`` (n log-spaced values; linear with ``lin:``)."""
    grid: dict[str, list[float]] = {}
    for item in items:
        name, sep, spec = item.partition("=")
        name = name.strip()
        if not sep or not name or not spec:
            raise UsageError(f"--grid {item!r}: expected NAME=v1,v2 or NAME=lo:hi:n")
        try:
            if ":" in spec:
                linear = spec.startswith("lin:")
                parts = spec.removeprefix("lin:").split(":")
                lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
                if n < 1 or len(parts) != 3:
                    raise ValueError
                if n == 1:
                    values = [lo]
                elif linear:
                    values = [lo + (hi - lo) * i / (n - 1) for i in range(n)]
                else:
                    if lo <= 0 or hi <= 0:
                        raise UsageError(f"--grid {item!r}: log spacing needs lo, hi > 0 (or lin:)")
                    a, b = math.log10(lo), math.log10(hi)
                    values = [10 ** (a + (b - a) * i / (n - 1)) for i in range(n)]
            else:
                values = [float(v) for v in spec.split(",") if v.strip()]
        except (ValueError, IndexError):
            raise UsageError(f"--grid {item!r}: expected NAME=v1,v2 or NAME=lo:hi:n") from None
        if not values or not all(math.isfinite(v) for v in values):
            raise UsageError(f"--grid {item!r}: values must be finite numbers")
        grid[name] = values
    return grid


def grid_gain_sets(
    base: GainSet, law: str, grid: dict[str, list[float]]
) -> list[tuple[dict[str, float], GainSet]]:
    section = base.for_law(law)
    names = {f.name: f for f in dataclasses.fields(section)}
    for name in grid:
        if name not in names:
            raise UsageError(
                f"--grid {name}: {law} has no parameter {name!r} (parameters: {', '.join(names)})"
            )
    from tankctl.config import typedload
    from tankctl.core.errors import ConfigError

    out = []
    keys = list(grid)
    for combo in itertools.product(*(grid[k] for k in keys)):
        values = dict(zip(keys, combo, strict=True))
        typed: dict[str, float | int] = {}
        for k, v in values.items():
            if isinstance(getattr(section, k), int) and not isinstance(getattr(section, k), bool):
                if v != int(v):
                    raise UsageError(f"--grid {k}={v:g}: {law}.{k} takes whole numbers")
                typed[k] = int(v)
            else:
                typed[k] = v
        try:
            new = typedload.replace(section, typed, source="--grid")
        except ConfigError as exc:
            raise UsageError(f"--grid: {exc}") from None
        out.append((values, dataclasses.replace(base, **{law: new})))
    return out


def chunks(
    law: str,
    points: Sequence[tuple[dict[str, float], GainSet]],
    plants: Sequence[tuple[str, Plant]],
    seeds: Sequence[int],
    rig: RigConfig,
    profile: Profile,
    period_s: float,
    size: int,
) -> Iterator[Chunk]:
    for start in range(0, len(points), size):
        part = points[start : start + size]
        yield Chunk(
            law,
            tuple(g for _, g in part),
            tuple(v for v, _ in part),
            tuple(plants),
            tuple(seeds),
            rig,
            profile,
            period_s,
            start,
        )


def run_chunk(chunk: Chunk) -> list[Row]:
    """Simulate one chunk; one metrics row per gain set × plant × seed."""
    res = simulate_batch(
        chunk.law,
        list(chunk.gains),
        [p for _, p in chunk.plants],
        list(chunk.seeds),
        rig=chunk.rig,
        profile=chunk.profile,
        period_s=chunk.period_s,
    )
    m = compute(res, disturbance_starts_s=disturbance_starts(chunk.profile))
    rows = []
    # Rows by gain set, then plant, then seed, whatever the batch's run order.
    order = sorted(range(res.runs), key=lambda i: (res.gain_index[i], res.plant_index[i], i))
    for i in order:
        g = int(res.gain_index[i])
        row: Row = {
            "law": chunk.law,
            "point": chunk.first_index + g,
            "gains": chunk.grid_values[g],
            "plant": chunk.plants[int(res.plant_index[i])][0],
            "seed": int(res.seed[i]),
        }
        for key, values in m.items():
            v = float(values[i])
            row[key] = None if v != v else v
        rows.append(row)
    return rows
