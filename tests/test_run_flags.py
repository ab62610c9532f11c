"""The flags of ``tankctl run`` come from one table (tankctl/runtime/flags.py): the parser,
``plan_run``, the run config overrides and the docs/cli.md table all follow it."""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import re
from pathlib import Path

from tankctl.cli.commands import run as run_command
from tankctl.config import RunConfig
from tankctl.runtime.flags import FLAG_OF, RUN_FLAGS
from tankctl.runtime.plan import plan_run

DOCS = Path(__file__).resolve().parent.parent / "docs" / "cli.md"


def run_parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser()
    run_command.register(top.add_subparsers())
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices["run"]


def test_every_flag_is_a_plan_run_keyword_and_config_flags_are_run_config_fields() -> None:
    params = inspect.signature(plan_run).parameters
    fields = {f.name for f in dataclasses.fields(RunConfig)}
    for flag in RUN_FLAGS:
        assert flag.key in params, flag
        assert not flag.config or flag.key in fields, flag
    assert len(FLAG_OF) == len(RUN_FLAGS)  # no key twice


def test_the_parser_is_built_from_the_table() -> None:
    parser = run_parser()
    by_flag = {s: a for a in parser._actions for s in a.option_strings}
    for flag in RUN_FLAGS:
        assert by_flag[flag.flag].dest == flag.key
    args = parser.parse_args(["--period", "0.05", "--setpoint", "40", "--seed", "3"])
    assert (args.period_s, args.setpoint_pct, args.seed) == (0.05, 40.0, 3)


def test_a_bad_override_names_the_flag_from_the_table() -> None:
    import pytest

    from tankctl.core.errors import UsageError

    with pytest.raises(UsageError, match=r"^--predictor: expected one of none, smith"):
        plan_run(predictor="kalman", setpoint_pct=40, duration_s=1, speed="max")


def test_docs_list_every_run_flag() -> None:
    listed = set(re.findall(r"^\| `(--[a-z-]+)` \|", DOCS.read_text(), re.M))
    flags = {s for a in run_parser()._actions for s in a.option_strings if a.help != "==SUPPRESS=="}
    assert flags - {"-h", "--help"} <= listed, sorted(flags - listed)
