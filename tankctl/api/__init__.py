"""The Python API (docs/api.md): runs from Python, an interactive rig session, logs
as arrays or DataFrames. Everything here drives the same runtime as the command line
(``tankctl.runtime``: plan, assembly, loop), with every safety check and the MCAP log."""

from tankctl.api.export import export_run
from tankctl.api.follow import Follow, FollowEnd, LogBatch, follow
from tankctl.api.liveplot import LivePlot, live_plot
from tankctl.api.result import Run, read_run
from tankctl.api.run import run
from tankctl.api.session import RigSession, open_rig

__all__ = [
    "Follow",
    "FollowEnd",
    "LivePlot",
    "LogBatch",
    "RigSession",
    "Run",
    "export_run",
    "follow",
    "live_plot",
    "open_rig",
    "read_run",
    "run",
]
