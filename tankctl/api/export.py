"""A log's samples as CSV or Parquet (``tankctl export``)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from tankctl.core.errors import UsageError
from tankctl.log.read import read_run
from tankctl.log.schema import SAMPLE_FIELDS

__all__ = ["PARQUET_HINT", "export_run"]

PARQUET_HINT = "--parquet needs pandas and pyarrow: pip install 'tankctl[data]' (or use --csv)"


def export_run(log: str | Path, out: str | Path, fmt: str = "csv") -> int:
    """Write the samples of ``log`` to ``out`` (never overwritten); returns the rows."""
    out = Path(out)
    if out.exists():
        raise UsageError(f"{out}: file already exists (refusing to overwrite)")
    if fmt not in ("csv", "parquet"):
        raise UsageError(f"unknown export format {fmt!r} (csv or parquet)")
    if fmt == "parquet":
        try:
            import pandas as pd
            import pyarrow  # noqa: F401  (pandas' parquet engine)
        except ImportError:
            raise UsageError(PARQUET_HINT) from None
    data = read_run(log)
    n = len(data)
    try:
        if fmt == "csv":
            with open(out, "w", newline="", encoding="utf-8") as f:
                w = csv.writer(f)
                w.writerow(SAMPLE_FIELDS)
                cols = [data.samples[name] for name in SAMPLE_FIELDS]
                for i in range(n):
                    w.writerow(_cell(c[i]) for c in cols)
        else:
            pd.DataFrame(data.samples).to_parquet(out, index=False)
    except OSError as exc:
        raise UsageError(f"{out}: cannot write: {exc.strerror}") from None
    return n


def _cell(value: object) -> object:
    # NaN (a held or tripped cycle's u_unclamped_v) as an empty cell, as spreadsheets expect.
    if isinstance(value, float) and math.isnan(value):
        return ""
    return value.item() if hasattr(value, "item") else value
