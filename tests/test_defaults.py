"""The documented defaults are the values the code uses: ``tankctl run --help``,
docs/install.md's table, the shipped run config and the gain sets' own descriptions."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

from tankctl.cli.main import build_parser
from tankctl.config import RunConfig, load_file, load_gains
from tankctl.config.files import shipped_dir

ROOT = Path(__file__).resolve().parent.parent
CODE = RunConfig()


def run_help() -> str:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    text = sub.choices["run"].format_help()  # type: ignore[attr-defined]
    return " ".join(text.split())  # argparse wraps lines


def test_run_help_states_the_code_s_defaults() -> None:
    text = run_help()
    assert f"default from the run config: {CODE.gains}" in text
    assert f"default from the run config: {CODE.controller}" in text
    assert f"default {CODE.period_s:g} s" in text
    assert f"default: the run config's log_dir, {CODE.log_dir}" in text


def test_the_shipped_run_config_sets_what_the_code_defaults_to() -> None:
    path = shipped_dir() / "config" / "run.yaml"
    shipped = load_file(RunConfig, path)
    for f in dataclasses.fields(RunConfig):
        assert getattr(shipped, f.name) == getattr(CODE, f.name), f.name


def test_the_docs_defaults_table_is_the_code_s() -> None:
    text = (ROOT / "docs" / "install.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| (\w+) \| `--[\w-]+` \| `([^`]+)` \|$", text, re.M)
    assert len(rows) == 6
    for name, value in rows:
        assert value == str(getattr(CODE, name)), name


def test_no_other_gain_set_calls_itself_the_default() -> None:
    for path in sorted((shipped_dir() / "config" / "gains").glob("*.yaml")):
        gains, _ = load_gains(str(path))
        says_default = "default" in (gains.description + path.read_text().splitlines()[0])
        assert not says_default or path.stem == CODE.gains, path.name
