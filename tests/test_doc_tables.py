"""Measured tables in the docs are written by the command that measures them
(``tankctl/core/docblock.py``), and the deterministic ones cannot drift.

Each generated block names its command; every command found must be one of
``REGENERATED`` (recomputed here, lock-step, and compared) or ``EXCLUDED`` (with the
reason it is too slow for the per-commit tests; rerun the command to refresh it).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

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


def test_reproduce_tables_in_the_docs_are_what_reproduce_computes() -> None:
    # 24 lock-step runs of 1000 s, about 6 s of CPU on one process.
    from tankctl.experiments.report import DOC, DOCS_COMMAND, docs_text
    from tankctl.experiments.reproduce import reproduce

    assert DOCS_COMMAND == REPRODUCE
    fresh = docs_text(reproduce(jobs=1))
    stale = _stale(REPRODUCE, fresh)
    assert not stale, f"tables that drifted from the code: {stale}; run `{REPRODUCE}`\n{fresh}"
    assert {str(p.relative_to(ROOT)) for p, b in doc_blocks() if b.command == REPRODUCE} == {DOC}


def test_grid_table_in_the_docs_is_what_the_script_computes() -> None:
    # 6 gain sets × 44 plants in two batches, about 11 s of CPU.
    script = _script("grid_eval")
    assert script.COMMAND == GRID
    fresh = script.table()
    stale = _stale(GRID, fresh)
    assert not stale, f"tables that drifted from the code: {stale}; run `{GRID}`\n{fresh}"
    assert {str(p.relative_to(ROOT)) for p, b in doc_blocks() if b.command == GRID} == {script.DOC}


def test_robustness_table_in_the_docs_is_what_the_study_computes() -> None:
    # 3 controllers × 44 plants on the batch simulator, about 16 s of CPU; the study's
    # defaults, as the command loads them (tankctl/cli/commands/study.py).
    from tankctl.analysis.identify import Fopdt
    from tankctl.analysis.model_file import load_model
    from tankctl.batch.commissioning import default_gains_name
    from tankctl.cli.commands.study import DOC
    from tankctl.config import FopdtPlant, load_gains, load_profile, load_rig
    from tankctl.experiments.robustness import docs_command, markdown_table, run_study

    assert docs_command(per_plant=False, laws=["ntsmc"]) == ROBUSTNESS
    model = load_model("eq29")[0].plant
    assert isinstance(model, FopdtPlant)
    study = run_study(
        load_gains(default_gains_name())[0],
        rig=load_rig("sim")[0],
        profile=load_profile("paper")[0],
        model=Fopdt(model.gain, model.tau_s, model.dead_time_s),
    )
    fresh = markdown_table(study)
    stale = _stale(ROBUSTNESS, fresh)
    assert not stale, f"tables that drifted from the code: {stale}; run `{ROBUSTNESS}`\n{fresh}"
    assert {str(p.relative_to(ROOT)) for p, b in doc_blocks() if b.command == ROBUSTNESS} == {DOC}


def test_replace_block_rewrites_only_the_block() -> None:
    text = "a\n<!-- generated by X -->\nold\n<!-- end generated -->\nb\n"
    new = replace_block(text, "X", "new")
    assert new == "a\n<!-- generated by X -->\nnew\n<!-- end generated -->\nb\n"
    assert blocks(new)[0].body == "new\n"
    with pytest.raises(KeyError):
        replace_block(text, "Y", "new")
    with pytest.raises(ValueError, match="never closed"):
        blocks("<!-- generated by X -->\nrow\n")
