"""A log's samples as CSV or Parquet (``tankctl export``).

The table is written to a temporary file in the target's folder and only then put
in place (a hard link, which refuses an existing name, or a rename where there are
no hard links): a full disk or an interrupted export leaves no partial file, so the
next export is not refused by a half-written one. ``-`` writes to standard output.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import IO, Any

from tankctl.core.errors import TankctlError, UsageError
from tankctl.log.read import read_run
from tankctl.log.schema import SAMPLE_FIELDS

__all__ = ["PARQUET_HINT", "STDOUT", "export_run"]

PARQUET_HINT = "--parquet needs pandas and pyarrow: pip install 'tankctl[data]' (or use --csv)"
STDOUT = "-"
"""The output name that means standard output."""


def export_run(log: str | Path, out: str | Path, fmt: str = "csv") -> int:
    """Write the samples of ``log`` to ``out`` (never overwritten; ``"-"``: standard
    output); returns the rows."""
    to_stdout = str(out) == STDOUT
    out = Path(out)
    if not to_stdout and out.exists():
        raise UsageError(f"{out}: file already exists (refusing to overwrite)")
    if fmt not in ("csv", "parquet"):
        raise UsageError(f"unknown export format {fmt!r} (csv or parquet)")
    if fmt == "parquet":
        try:
            import pandas  # noqa: F401
            import pyarrow  # noqa: F401  (pandas' parquet engine)
        except ImportError:
            raise UsageError(PARQUET_HINT) from None
    data = read_run(log)
    if to_stdout:
        _to_stdout(data.samples, len(data), fmt)
    else:
        _to_file(data.samples, len(data), fmt, out)
    return len(data)


def _write(samples: dict[str, Any], n: int, fmt: str, f: IO[bytes]) -> None:
    if fmt == "csv":
        text = io.TextIOWrapper(f, encoding="utf-8", newline="", write_through=True)
        try:
            w = csv.writer(text)
            w.writerow(SAMPLE_FIELDS)
            cols = [samples[name] for name in SAMPLE_FIELDS]
            for i in range(n):
                w.writerow(_cell(c[i]) for c in cols)
            text.flush()
        finally:
            text.detach()  # the caller owns f
    else:
        import pandas as pd

        pd.DataFrame(samples).to_parquet(f, index=False)


def _to_stdout(samples: dict[str, Any], n: int, fmt: str) -> None:
    buf = io.BytesIO() if fmt == "parquet" else None  # Parquet needs a seekable file
    try:
        if buf is not None:
            _write(samples, n, fmt, buf)
            sys.stdout.buffer.write(buf.getvalue())
        else:
            _write(samples, n, fmt, sys.stdout.buffer)
        sys.stdout.buffer.flush()
    except OSError as exc:
        raise TankctlError(f"standard output: cannot write: {exc.strerror or exc}") from None


def _to_file(samples: dict[str, Any], n: int, fmt: str, out: Path) -> None:
    folder = out.parent
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".part", dir=folder)
    except OSError as exc:
        raise TankctlError(f"{out}: cannot write: {exc.strerror or exc}") from None
    tmp = Path(tmp_name)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # the permissions a plain open() would have given
        with open(fd, "wb") as f:
            _write(samples, n, fmt, f)
            f.flush()
            os.fsync(f.fileno())
        _put_in_place(tmp, out)
    except OSError as exc:
        raise TankctlError(f"{out}: cannot write: {exc.strerror or exc}") from None
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


def _put_in_place(tmp: Path, out: Path) -> None:
    """``tmp`` becomes ``out``, never replacing a file that appeared meanwhile."""
    try:
        os.link(tmp, out)  # fails with EEXIST: no overwrite, no window
    except FileExistsError:
        raise UsageError(f"{out}: file already exists (refusing to overwrite)") from None
    except OSError:  # no hard links here (FAT, some network shares): a rename
        if out.exists():
            raise UsageError(f"{out}: file already exists (refusing to overwrite)") from None
        os.replace(tmp, out)


def _cell(value: object) -> object:
    # NaN (a held or tripped cycle's u_unclamped_v) as an empty cell, as spreadsheets expect.
    if isinstance(value, float) and math.isnan(value):
        return ""
    return value.item() if hasattr(value, "item") else value
