"""reproduce: the paper's Tables 2–4 beside ours, report and figures."""

from __future__ import annotations

import pytest

from tankctl.analysis.render import markdown_table
from tankctl.analysis.steps import RunMetrics
from tankctl.analysis.tables import TABLES, Case, Results, Table, TableSpec, all_cases
from tankctl.experiments.reproduce import reproduce

# `tankctl reproduce --out DIR` on a fresh checkout (its output, report, metrics and
# figures) runs once, in tests/test_doc_tables.py, which checks the docs' tables against
# the same report: 24 runs and 24 figures are 45 s of CPU.


def test_paper_gains_limit_cycle_and_tuned_gains_regulate() -> None:
    """What the tables say, checked on the metrics (docs/laws.md: the paper's gains do not
    regulate Eq 29)."""
    only = [Case(law, g, "nominal") for law in ("ntsmc",) for g in ("paper", "tuned")]
    repro = reproduce([TableSpec("t", tuple(only), lambda r: [])])
    paper, tuned = (repro.results()[c] for c in only)
    assert paper.steps[0].settling_time_s is None  # the limit cycle
    assert paper.chattering.amplitude_v == pytest.approx(2.5)  # rail to rail
    assert tuned.steps[0].settling_time_s is not None
    assert tuned.chattering.amplitude_v is not None and tuned.chattering.amplitude_v < 0.5
    assert 43.0 < tuned.errors.iae_v_s < paper.errors.iae_v_s  # above the ≈ 43 V·s floor


def test_the_shipped_default_ntsmc_is_in_every_table_beside_paper_and_tuned() -> None:
    """The law tankctl ships (config/run.yaml gains: default) is what a reader of the
    tables must see; on Eq 29 it beats the tuned set (README: IAE 48.8 against 53.0)."""
    from tankctl.analysis.tables import paper_cases
    from tankctl.config import load_run_config

    assert load_run_config(None)[0].gains == "default"
    wanted = {Case("ntsmc", g, p) for g in ("paper", "tuned", "default") for p in ("nominal",
              "robust")}  # fmt: skip
    assert wanted <= set(paper_cases())
    results = reproduce([TableSpec("d", tuple(sorted(wanted)), lambda r: [])]).results()
    tables = [t for spec in TABLES for t in spec.build(results)]
    for table in tables:  # Tables 2-4 and the gains table, both plants
        gains = [row[1] for row in table.rows if row[0] == "NTSMC"]
        assert gains.count("default") == 1, (table.title, gains)
        assert gains.index("paper") < gains.index("tuned") < gains.index("default")
    default, tuned = (results[Case("ntsmc", g, "nominal")] for g in ("default", "tuned"))
    assert default.errors.iae_v_s < tuned.errors.iae_v_s


def test_adding_a_table_is_appending_a_builder() -> None:
    """Another table (e.g. paper vs tuned vs SMCr vs PID) is a TableSpec with its cases;
    reproduce runs only what the tables need."""
    case = Case("pid", "tuned", "robust")

    def build(results: Results) -> list[Table]:
        m: RunMetrics = results[case]
        table = Table("PID on Eq 31", ["controller", "gains", "IAE (V·s)"])
        table.add(["PID", "tuned", f"{m.errors.iae_v_s:.1f}"])
        return [table]

    repro = reproduce([TableSpec("extra", (case,), build)])
    assert [r.case for r in repro.runs] == [case]
    (table,) = repro.tables
    assert table.rows[0][:2] == ["PID", "tuned"] and float(table.rows[0][2]) > 40
    assert "| PID | tuned |" in markdown_table(table)


def test_the_tables_need_twenty_four_runs() -> None:
    # 16 for the paper's tables (3 laws x 2 gain sets + the default NTSMC + PID, x 2
    # plants) and 8 more for the gains table (tuned-robust NTSMC, SMCr, SIMC PI and
    # lambda-PI, x 2 plants)
    cases = all_cases(TABLES)
    assert len(cases) == len(set(cases)) == 24
    assert {c.plant for c in cases} == {"nominal", "robust"}
    assert Case("pid", "paper", "nominal") not in cases  # the paper has no PID


def test_processes_do_not_change_the_results() -> None:
    cases = (Case("smc", "paper", "nominal"), Case("pid", "tuned", "robust"))
    spec = [TableSpec("t", cases, lambda r: [])]
    one, two = reproduce(spec, jobs=1), reproduce(spec, jobs=2)
    assert [r.case for r in two.runs] == list(cases)
    for a, b in zip(one.runs, two.runs, strict=True):  # all but the measured loop timing
        assert a.metrics.steps == b.metrics.steps and a.metrics.errors == b.metrics.errors
        assert a.metrics.chattering == b.metrics.chattering
        assert a.metrics.disturbances == b.metrics.disturbances


def test_reference_pi_rows_are_computed_from_the_model(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """SIMC and lambda-PI come from config/models/eq29.yaml through tankctl's PID law;
    the gains table shows them beside the laws, and they regulate (issue 12 table)."""
    from tankctl.analysis.render import print_table
    from tankctl.analysis.tables import gains_table
    from tankctl.experiments.reproduce import reference_pi

    simc = reference_pi("simc-pi").pid
    assert simc is not None and simc.kp == pytest.approx(35.0 / (0.64 * 8.0))
    cases = tuple(Case("pid", g, "nominal") for g in ("simc-pi", "lambda-pi"))
    repro = reproduce([TableSpec("t", cases, gains_table)])
    simc_m, lam_m = (repro.results()[c] for c in cases)
    for m in (simc_m, lam_m):
        assert all(s.settling_time_s is not None for s in m.steps)
        # Above the 47/50 V·s: tankctl's PID freezes its integral at the clamp
        # (conditional integration) where the PIs tracked it (back-calculation).
        assert 43.0 < m.errors.iae_v_s < 65.0
    assert max(s.overshoot_pct for s in lam_m.steps) < 2.0  # lambda = 3 theta: no overshoot
    nominal = repro.tables[0]
    print_table(nominal)
    out = capsys.readouterr().out
    assert "SIMC PI" in out and "λ-PI" in out and "from the Eq 29 model" in out
    assert [r[0] for r in nominal.rows] == ["SIMC PI", "λ-PI"]


def test_write_docs_refuses_another_seed(capsys: pytest.CaptureFixture[str]) -> None:
    from tankctl.cli import main as cli

    # The docs quote the rig file's seed; refused before any run.
    assert cli.main(["reproduce", "--write-docs", "--seed", "3"]) == 2
    err = capsys.readouterr().err
    assert "--write-docs: the docs quote the rig file's seed" in err
    assert len(err.strip().splitlines()) == 1, err
