"""tankctl tune (small budget, the result loads and runs), tankctl sweep (local, Dask)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tankctl.cli.main import main
from tankctl.config import load_gains
from tankctl.runtime.lockstep import sim_plan, simulate


def test_small_tune_writes_a_gain_set_that_loads_and_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "mine.yaml"
    code = main(
        [
            "tune",
            "--controller",
            "ntsmc",
            "--profile",
            "paper",
            "--plants",
            "eq29,eq31",
            "--budget",
            "8",
            "--popsize",
            "4",
            "--seed",
            "3",
            "-o",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    assert "paper" in printed and "tuned" in printed and "IAE" in printed
    gains, _ = load_gains(str(out))
    record = gains.provenance["ntsmc"]
    assert record["tool"] == "tankctl tune"
    assert record["budget"] == 8 and record["seed"] == 3
    assert record["plants"] == ["eq29", "eq31"]
    assert record["evaluations"] == 8
    assert set(record["metrics"]) == {"eq29", "eq31"}
    assert record["objective"]["value"] <= record["objective"]["start_value"] + 1e-12
    # The other laws came along from the start set, with their own provenance.
    start = load_gains("tuned")[0]
    assert gains.pid == start.pid and gains.provenance["pid"] == start.provenance["pid"]
    # Usable as --gains PATH, and the recorded metrics are the file's values' metrics.
    run = simulate(sim_plan(controller="ntsmc", gains=str(out), profile="paper"))
    assert run.result.exit_code == 0
    iae = float(abs(run.samples["e_v"]).sum() * 0.1)
    assert iae == pytest.approx(record["metrics"]["eq29"]["iae"], rel=1e-3)
    # No overwrite without --force.
    assert main(["tune", "--controller", "ntsmc", "--budget", "2", "-o", str(out)]) == 2


def test_tune_refuses_bad_flags_with_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tune", "--controller", "ntsmc", "--plants", "mars"]) == 2
    assert "unknown plant 'mars'" in capsys.readouterr().err
    # --controller defaults to the run config's law (ntsmc); a bad budget is refused.
    assert main(["tune", "--budget", "0"]) == 2
    assert "--budget: must be at least 1" in capsys.readouterr().err
    assert main(["tune", "--controller", "pid", "--gains", "paper", "--budget", "5"]) == 2
    assert "no 'pid' section" in capsys.readouterr().err


def _rows(path: Path) -> list[dict[str, object]]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_sweep_grid_on_local_processes(tmp_path: Path) -> None:
    out = tmp_path / "sweep.jsonl"
    code = main(
        [
            "sweep",
            "--controller",
            "smc",
            "--grid",
            "rho=0.02,0.05",
            "--grid",
            "phi=0.1:1:3",
            "--plants",
            "eq29,eq31",
            "--seeds",
            "1,2",
            "--chunk",
            "3",
            "--workers",
            "2",
            "--profile",
            "paper",
            "-o",
            str(out),
        ]
    )
    assert code == 0
    rows = _rows(out)
    assert len(rows) == 2 * 3 * 2 * 2
    assert {r["plant"] for r in rows} == {"eq29", "eq31"}
    assert {r["seed"] for r in rows} == {1, 2}
    assert {(r["gains"]["rho"], round(r["gains"]["phi"], 6)) for r in rows} == {  # type: ignore[index]
        (rho, phi) for rho in (0.02, 0.05) for phi in (0.1, 0.316228, 1.0)
    }
    # Same numbers in one process: the pool changes where, not what.
    single = tmp_path / "one.jsonl"
    assert (
        main(
            [
                "sweep",
                "--controller",
                "smc",
                "--grid",
                "rho=0.02,0.05",
                "--grid",
                "phi=0.1:1:3",
                "--plants",
                "eq29,eq31",
                "--seeds",
                "1,2",
                "--workers",
                "1",
                "-o",
                str(single),
            ]
        )
        == 0
    )
    assert _rows(single) == rows


def test_sweep_refuses_unknown_parameters(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", "--controller", "smc", "--grid", "h9=1,2"]) == 2
    assert "smc has no parameter 'h9'" in capsys.readouterr().err
    assert main(["sweep", "--controller", "smc", "--grid", "rho=a,b"]) == 2


def test_sweep_on_a_dask_local_cluster(tmp_path: Path) -> None:
    distributed = pytest.importorskip(
        "distributed", reason="Dask distributed is not installed (pip install 'tankctl[dask]')"
    )
    out = tmp_path / "dask.jsonl"
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        code = main(
            [
                "sweep",
                "--controller",
                "pid",
                "--grid",
                "kp=1,2,3",
                "--plants",
                "eq29",
                "--chunk",
                "1",
                "--scheduler",
                cluster.scheduler_address,
                "-o",
                str(out),
            ]
        )
    assert code == 0
    rows = _rows(out)
    assert [r["gains"]["kp"] for r in rows] == [1.0, 2.0, 3.0]  # type: ignore[index]
    local = tmp_path / "local.jsonl"
    assert (
        main(
            [
                "sweep",
                "--controller",
                "pid",
                "--grid",
                "kp=1,2,3",
                "--plants",
                "eq29",
                "--workers",
                "1",
                "-o",
                str(local),
            ]
        )
        == 0
    )
    assert _rows(local) == rows
