"""Measured tables in the docs are written by the command that measures them
(``tankctl/core/docblock.py``), and the deterministic ones cannot drift.

Each generated block names its command; every command found must be one of
``REGENERATED`` (recomputed here, lock-step, and compared) or ``EXCLUDED`` (with the
reason it is too slow for the per-commit tests; rerun the command to refresh it).
The robustness study and reproduce are run once each, as a user runs them (``--out DIR``),
and their blocks compared with the tables the command wrote there; the commands' own
checks use the same run.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from tankctl.core.docblock import Block, blocks, replace_block

ROOT = Path(__file__).resolve().parent.parent

CONTROL_TABLE = "python scripts/control_table.py --write-docs"
REPRODUCE = "tankctl reproduce --write-docs"
ROBUSTNESS = "tankctl study robustness --write-docs"
GRID = "python scripts/grid_eval.py --write-docs"
REGENERATED = {CONTROL_TABLE, REPRODUCE, ROBUSTNESS, GRID}
EXCLUDED = {
    "tankctl study robustness --per-plant --laws ntsmc,tsmc,smc,smcr --write-docs": (
        "6 controllers × 44 plants of 1000 s, each law computed from every plant's model: "
        "about 55 s of CPU"
    ),
    "tankctl tune --report --write-docs": (
        "54 batch runs of 1000 s (18 gain × plant rows, with and without a Smith predictor): "
        "about 30 s of CPU, longer than every other test file here"
    ),
}


def doc_blocks() -> list[tuple[Path, Block]]:
    docs = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    return [(p, b) for p in docs for b in blocks(p.read_text(encoding="utf-8"))]


def _script(name: str) -> ModuleType:
    path = ROOT / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"_doc_{name}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _stale(command: str, fresh: str) -> list[str]:
    return [
        f"{p.relative_to(ROOT)}:{b.line}"
        for p, b in doc_blocks()
        if b.command == command and b.body != fresh
    ]


def test_every_generated_block_names_a_known_command() -> None:
    found = doc_blocks()
    assert {b.command for _, b in found} >= REGENERATED  # the regenerated ones are there
    unknown = [
        f"{p.name}:{b.line}: {b.command}"
        for p, b in found
        if b.command not in REGENERATED and b.command not in EXCLUDED
    ]
    assert not unknown, f"blocks from commands this test does not know: {unknown}"
    empty = [f"{p.name}:{b.line}" for p, b in found if not b.body.strip()]
    assert not empty, f"generated blocks with nothing in them: {empty}"


def test_control_table_in_the_docs_is_what_the_script_computes() -> None:
    script = _script("control_table")
    assert script.COMMAND == CONTROL_TABLE
    fresh = script.table()
    stale = _stale(CONTROL_TABLE, fresh)
    assert not stale, f"tables that drifted from the code: {stale}; run `{CONTROL_TABLE}`\n{fresh}"
    assert {str(p.relative_to(ROOT)) for p, b in doc_blocks() if b.command == CONTROL_TABLE} == (
        set(script.DOCS)
    )


@pytest.fixture(scope="module")
def reproduce_command(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Path]:
    """`tankctl reproduce --out DIR` in a process of its own on this checkout's files (as
    tests/conftest.py's tankctl_cmd and subprocess_env): 24 lock-step runs of 1000 s and
    24 figures, run once for the docs' tables and the fresh-checkout test below."""
    env = dict(os.environ)
    env["TANKCTL_HOME"] = str(ROOT)
    for name in ("TANKCTL_RIG", "COLUMNS", "LINES"):
        env.pop(name, None)
    out_dir = tmp_path_factory.mktemp("repro") / "repro"
    out = subprocess.run(
        [sys.executable, "-m", "tankctl", "reproduce", "--out", str(out_dir)],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,  # 24 runs and 24 figures on a shared 2-core machine
        check=False,
    )
    assert out.returncode == 0, out.stderr
    return out.stdout, out_dir


def _tables(text: str) -> list[str]:
    """Markdown tables (each from its bold title to its notes), whatever blank lines
    separate them."""
    return re.split(r"\n+(?=\*\*)", text.strip("\n"))


def test_reproduce_tables_in_the_docs_are_what_reproduce_computes(
    reproduce_command: tuple[str, Path],
) -> None:
    # report.md holds the same tables as --write-docs (both markdown_table of each table,
    # tankctl/experiments/report.py), between the metric definitions and the figures;
    # docs_text joins them with one blank line.
    from tankctl.experiments.report import DOC, DOCS_COMMAND

    assert DOCS_COMMAND == REPRODUCE
    report = (reproduce_command[1] / "report.md").read_text(encoding="utf-8")
    start = report.index("(docs/experiments.md).\n\n") + len("(docs/experiments.md).\n\n")
    tables = _tables(report[start : report.index("\n## Figures\n")])
    assert len(tables) == 8 and all(t.startswith("**") for t in tables)  # Tables 2-4, gains
    fresh = "\n".join(t + "\n" for t in tables)
    stale = _stale(REPRODUCE, fresh)
    assert not stale, f"tables that drifted from the code: {stale}; run `{REPRODUCE}`\n{fresh}"
    assert {str(p.relative_to(ROOT)) for p, b in doc_blocks() if b.command == REPRODUCE} == {DOC}


def test_reproduce_on_a_fresh_checkout(reproduce_command: tuple[str, Path]) -> None:
    from tankctl.analysis.tables import TABLES, all_cases

    text, out_dir = reproduce_command
    for needle in ("Table 2", "Table 3", "Table 4", "Eq 29 plant", "Eq 31 plant",
                   "Laware 2023", "59.8", "79.92", "±1.064", "not settled"):  # fmt: skip
        assert needle in text, needle
    assert "24 lock-step runs" in text
    assert "Gains that regulate the dead time" in text
    report = (out_dir / "report.md").read_text()
    assert "| *NTSMC* | *Laware 2023* | *59.8* |" in report
    assert "Why our numbers differ" in report
    metrics = json.loads((out_dir / "metrics.json").read_text())
    assert len(metrics) == 24
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        assert "No figures" in report
    else:
        # one figure per law, gain set and plant (the paper's per-law layout)
        names = {f"{c.plant}-{c.gains}-{c.law}" for c in all_cases(TABLES)}
        assert len(names) == len(metrics) == 24  # 20 law runs and 4 reference PI runs
        assert {p.stem for p in out_dir.glob("*.png")} == names
        for name in names:
            png = out_dir / f"{name}.png"
            assert png.read_bytes()[:4] == b"\x89PNG" and f"({name}.png)" in report


def test_grid_table_in_the_docs_is_what_the_script_computes() -> None:
    # 6 gain sets × 44 plants in two batches, about 11 s of CPU.
    script = _script("grid_eval")
    assert script.COMMAND == GRID
    fresh = script.table()
    stale = _stale(GRID, fresh)
    assert not stale, f"tables that drifted from the code: {stale}; run `{GRID}`\n{fresh}"
    assert {str(p.relative_to(ROOT)) for p, b in doc_blocks() if b.command == GRID} == {script.DOC}


@pytest.fixture(scope="module")
def robustness_command(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], Path]:
    """`tankctl study robustness --json --out DIR` with the defaults `--write-docs` takes:
    3 controllers × 44 plants on the batch simulator, about 25 s of CPU, run once for the
    docs' table and the command's own tests below (tests/test_study_robustness.py has the
    grid and the bad input)."""
    from tankctl.cli import main as cli

    out = tmp_path_factory.mktemp("robustness")
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        assert cli.main(["study", "robustness", "--json", "--out", str(out)]) == 0
    return json.loads(stdout.getvalue()), out


def test_robustness_table_in_the_docs_is_what_the_study_computes(
    robustness_command: tuple[dict[str, Any], Path],
) -> None:
    # The command's robustness.md is its study's markdown_table, the body --write-docs
    # writes (tankctl/cli/commands/study.py), between a title and the notes.
    from tankctl.batch.commissioning import default_gains_name
    from tankctl.cli.commands.study import DOC
    from tankctl.experiments.robustness import NOTES, docs_command

    assert docs_command(per_plant=False, laws=["ntsmc"]) == ROBUSTNESS
    md = (robustness_command[1] / "robustness.md").read_text(encoding="utf-8")
    head = f"# Robustness study — gains {default_gains_name()}\n\n"
    tail = "\n" + NOTES + "\n"
    assert md.startswith(head) and md.endswith(tail), md
    fresh = md[len(head) : -len(tail)]
    stale = _stale(ROBUSTNESS, fresh)
    assert not stale, f"tables that drifted from the code: {stale}; run `{ROBUSTNESS}`\n{fresh}"
    assert {str(p.relative_to(ROOT)) for p, b in doc_blocks() if b.command == ROBUSTNESS} == {DOC}


def test_study_command(robustness_command: tuple[dict[str, Any], Path]) -> None:
    from tankctl.batch.commissioning import default_gains_name

    doc, out = robustness_command
    name = default_gains_name()  # the shipped default: the study follows it
    assert [c["controller"] for c in doc["controllers"]] == [
        f"NTSMC {name}", "SIMC PI", "λ-PI (λ = 3θ)"]  # fmt: skip
    for c in doc["controllers"]:
        assert c["plants"] == 44 and len(c["per_plant"]) == 44
        assert c["step1"]["judged"] == 44 and c["step2"]["judged"] == 32  # 12 weak FOPDT
    assert doc["controllers"][2]["limit_cycles"] == 0  # λ = 3θ holds the whole grid
    assert doc["setup"]["default_gains"] == name
    assert (out / "robustness.json").is_file()
    assert json.loads((out / "robustness.json").read_text()) == doc
    assert f"| NTSMC {name} |" in (out / "robustness.md").read_text()


def test_study_judges_one_plant_as_the_runtime_does(
    robustness_command: tuple[dict[str, Any], Path],
) -> None:
    """Two plants of the command's study: the weak FOPDT is judged on its first step only,
    and the √h tank with 8 s dead time, re-run on the scalar lock-step runtime, gives the
    same limit-cycle amplitude and overshoot."""
    import numpy as np

    from tankctl.analysis.steps import analyze
    from tankctl.batch.commissioning import default_gains_name
    from tankctl.config import load_gains
    from tankctl.experiments.robustness import grid
    from tankctl.runtime.lockstep import sim_plan, simulate

    default = load_gains(default_gains_name())[0]
    ntsmc = robustness_command[0]["controllers"][0]
    assert ntsmc["controller"] == f"NTSMC {default.name}"
    plants = {p["plant"]: p for p in ntsmc["per_plant"]}
    weak = plants["fopdt K0.45 T25 L2"]
    assert weak["steps_judged"] == 1 and len(weak["overshoot_pct"]) == 1  # cannot reach 50 %
    tank = plants["sqrt-h K0.64 T35 L8"]
    assert tank["steps_judged"] == 2

    plant = next(p.plant for p in grid() if p.key == "sqrt-h K0.64 T35 L8")
    plan = sim_plan(controller="ntsmc", gains=default, profile="paper", plant=plant)
    run = simulate(plan)
    t, level = run.samples["t_s"], run.samples["level_pct"]
    pre = (t >= 400.0 - 1e-9) & (t < 600.0 - 1e-9)
    end = t > t[-1] - 100.0 + 1e-9
    amp = max(np.ptp(level[pre]), np.ptp(level[end])) / 2.0
    assert tank["limit_cycle_pct"] == pytest.approx(amp, abs=1e-6)
    m = analyze(run.samples, steps=plan.setpoints, disturbances=[(800.0, 10.0)],
                options=None)  # fmt: skip
    # The batch's overshoot is on the raw level, analyze's on a 1 s average: close.
    assert tank["overshoot_pct"][0] == pytest.approx(m.steps[0].overshoot_pct, abs=1.0)


def test_replace_block_rewrites_only_the_block() -> None:
    text = "a\n<!-- generated by X -->\nold\n<!-- end generated -->\nb\n"
    new = replace_block(text, "X", "new")
    assert new == "a\n<!-- generated by X -->\nnew\n<!-- end generated -->\nb\n"
    assert blocks(new)[0].body == "new\n"
    with pytest.raises(KeyError):
        replace_block(text, "Y", "new")
    with pytest.raises(ValueError, match="never closed"):
        blocks("<!-- generated by X -->\nrow\n")
