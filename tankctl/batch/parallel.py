"""Independent jobs (lock-step runs, figures) on a few local processes.

Each job is deterministic on its own (seeded), so the results do not depend on how
many processes run them. ``fork`` where the platform has it (cheap: the workers share
the parent's imports); one process runs the jobs in order.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import TypeVar

T = TypeVar("T")
R = TypeVar("R")


def default_jobs() -> int:
    return max(1, min(2, os.cpu_count() or 1))


def map_jobs(fn: Callable[[T], R], items: Sequence[T], jobs: int) -> list[R]:
    """``[fn(x) for x in items]``, on up to ``jobs`` processes (``fn`` must be picklable)."""
    if jobs <= 1 or len(items) < 2:
        return [fn(x) for x in items]
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else None)
    with ProcessPoolExecutor(max_workers=min(jobs, len(items)), mp_context=ctx) as pool:
        return list(pool.map(fn, items))
