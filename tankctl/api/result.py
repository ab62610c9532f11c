"""A run as Python sees it: the log's samples as numpy arrays, its events, the metrics
``tankctl analyze`` prints, and how it ended."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tankctl.log.read import RunData
from tankctl.log.read import read_run as _read_log

if TYPE_CHECKING:
    from tankctl.analysis.steps import RunMetrics

__all__ = ["Run", "read_run"]


@dataclass
class Run:
    """One logged run. ``run["level_pct"]`` is a sample column (numpy array)."""

    data: RunData
    exit_code: int | None = None
    """How the run ended (0 done, 1 fault, 130 interrupted); None if the log does not say."""
    reason: str = ""
    _metrics: RunMetrics | None = field(default=None, repr=False)

    @property
    def path(self) -> Path:
        return self.data.path

    @property
    def samples(self) -> dict[str, np.ndarray]:
        """Columns by field name (``t_s``, ``level_pct``, ``setpoint_pct``, ``u_v`` ...)."""
        return self.data.samples

    @property
    def events(self) -> list[dict[str, Any]]:
        return self.data.events

    @property
    def controller(self) -> str:
        return self.data.run.get("controller", "")

    def __getitem__(self, column: str) -> np.ndarray:
        return self.data.samples[column]

    def __len__(self) -> int:
        return len(self.data)

    @property
    def metrics(self) -> RunMetrics:
        """What ``tankctl analyze`` prints (steps, error indices, chattering, timing)."""
        if self._metrics is None:
            from tankctl.analysis.steps import analyze_run

            self._metrics = analyze_run(self.data)
        return self._metrics

    def summary(self) -> str:
        """The ``tankctl analyze`` table as text."""
        import io

        from rich.console import Console

        from tankctl.analysis.render import print_metrics

        buf = io.StringIO()
        print_metrics(self.metrics, Console(file=buf, width=100, color_system=None))
        return buf.getvalue()

    def to_pandas(self) -> Any:
        """The samples as a pandas DataFrame indexed by ``t_s`` (needs the ``data`` extra)."""
        try:
            import pandas as pd
        except ImportError:
            from tankctl.core.errors import UsageError

            raise UsageError("to_pandas needs pandas: pip install 'tankctl[data]'") from None
        return pd.DataFrame(self.data.samples).set_index("t_s", drop=False)


def read_run(path: str | Path) -> Run:
    """Any tankctl log (finished, or cut short by a killed writer)."""
    data = _read_log(path)
    code: int | None = None
    reason = ""
    for ev in data.events:
        details = ev.get("details") or {}
        if ev.get("kind") == "mode" and details.get("new") == "STOPPED":
            code = details.get("exit_code") if isinstance(details.get("exit_code"), int) else None
            reason = str(ev.get("message", "")).removeprefix("STOPPED: ")
    return Run(data, code, reason)
