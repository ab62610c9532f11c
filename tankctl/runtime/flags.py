"""The flags of ``tankctl run``, listed once: the command line is built from this table,
``plan_run`` takes the same names, and a flag's config key names it in error messages.

No imports: building the parser (every command line) stays cheap.
"""

from typing import NamedTuple


class RunFlag(NamedTuple):
    flag: str
    """On the command line, e.g. ``--period``."""
    key: str
    """The keyword of ``plan_run`` and the ``argparse`` destination, e.g. ``period_s``."""
    help: str
    """``{run.FIELD}`` is filled with the code's default when help is printed."""
    metavar: str | None = None
    kind: str = "text"
    """text, number (ASCII float), integer (ASCII int), switch (on/off)."""
    config: bool = False
    """The flag overrides the run config's field named ``key`` (``config/run.yaml``)."""


RUN_FLAGS: tuple[RunFlag, ...] = (
    RunFlag(
        "--controller",
        "controller",
        "control law: {laws}, your own as MODULE:CLASS (docs/laws-custom.md) or an installed "
        "tankctl.laws entry point (default from the run config: {run.controller})",
        "LAW",
        config=True,
    ),
    RunFlag("--setpoint", "setpoint_pct", "level setpoint, percent", "PCT", "number", True),
    RunFlag("--rig", "rig", "rig file (default: sim, or $TANKCTL_RIG)", "NAME|PATH", config=True),
    RunFlag(
        "--gains",
        "gains",
        "gain set (default from the run config: {run.gains}; 'paper' = Table 1)",
        "NAME|PATH",
        config=True,
    ),
    RunFlag(
        "--config",
        "config",
        "run config (default: the first config/run.yaml in the search order, see tankctl paths)",
        "PATH",
    ),
    RunFlag("--profile", "profile", "experiment profile, e.g. paper", "NAME|PATH", config=True),
    RunFlag("--duration", "duration_s", "run length in seconds", "S", "number", True),
    RunFlag(
        "--period", "period_s", "sample period (default {run.period_s:g} s)", "S", "number", True
    ),
    RunFlag(
        "--speed",
        "speed",
        "real time (1), N× real time, or lock-step (max); sim only",
        "1|N|max",
        config=True,
    ),
    RunFlag(
        "--log",
        "log",
        "MCAP log path (default {run.log_dir}/<UTC>-<law>.mcap in the current folder)",
        "PATH",
        config=True,
    ),
    RunFlag(
        "--log-dir",
        "log_dir",
        "folder for the log (default: the run config's log_dir, {run.log_dir})",
        "DIR",
        config=True,
    ),
    RunFlag("--seed", "seed", "sim noise seed (default from the rig file)", "N", "integer"),
    RunFlag(
        "--realtime",
        "realtime",
        "SCHED_FIFO, CPU pinning and gc off for the loop thread, where permitted",
        kind="switch",
        config=True,
    ),
    RunFlag(
        "--predictor",
        "predictor",
        "dead-time compensation in front of the law: none or smith (default none)",
        "none|smith",
        config=True,
    ),
    RunFlag(
        "--predictor-model",
        "predictor_model",
        "model file with a 'predictor:' section (gain, tau_s, dead_time_s); default: the rig "
        "file's, or the sim plant",
        "PATH",
        config=True,
    ),
    RunFlag(
        "--sim-ao",
        "sim_ao",
        "sim only: keep the virtual analog output in this register file, readable from other "
        "processes (default: a temporary file owned by the supervisor)",
        "PATH",
    ),
)
"""The flags that make a run plan. The others of ``tankctl run`` (--fault, --no-console,
--commands, --foxglove, --no-supervisor) choose how the plan is run and live beside it."""

FLAG_OF: dict[str, str] = {f.key: f.flag for f in RUN_FLAGS}
"""``period_s`` → ``--period``: error messages name the flag the user typed."""
