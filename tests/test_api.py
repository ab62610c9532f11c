"""The Python API (docs/api.md): its examples run as written, and what they promise
holds (0 V on every way out of a session, trips, exports, a cheap ``import tankctl``)."""

from __future__ import annotations

import csv
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
from mcap_check import read_validated

import tankctl
from tankctl.core.errors import TankctlError, UsageError

ROOT = Path(__file__).resolve().parent.parent


def code_blocks(doc: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", doc.read_text(encoding="utf-8"), re.S | re.M)


@pytest.fixture
def lab(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An empty working folder; named files come from the shipped defaults."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("TANKCTL_HOME", str(tmp_path / "no-user-config"))
    monkeypatch.delenv("TANKCTL_RIG", raising=False)
    return tmp_path


def test_the_examples_in_docs_api_md_run(lab: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocks = code_blocks(ROOT / "docs" / "api.md")
    assert len(blocks) >= 6
    namespace: dict[str, object] = {}
    for i, block in enumerate(blocks):
        try:
            exec(compile(block, f"docs/api.md block {i + 1}", "exec"), namespace)
        except Exception as exc:
            raise AssertionError(f"docs/api.md block {i + 1} failed: {exc!r}\n{block}") from exc
    logs = sorted((lab / "runs").glob("*.mcap"))
    assert len(logs) == 4  # run, session, tripped session, session refusing a str
    for log in [*logs, lab / "live.mcap", lab / "plotted.mcap"]:  # + the Notebooks section's
        read_validated(log)
    assert "finished" in capsys.readouterr().out


def test_a_session_left_by_an_exception_ends_at_0_v_with_the_log_finished(lab: Path) -> None:
    with (
        pytest.raises(ValueError, match="student bug"),
        tankctl.open_rig("sim", speed="max", log=str(lab / "s.mcap")) as rig,
    ):
        for t in rig.clock(60):
            rig.set_output_v(4.0)
            if t >= 10.0:
                raise ValueError("student bug")
    assert rig.result is not None and "ValueError" in rig.result.reason
    topics = read_validated(lab / "s.mcap")
    samples = topics["/tank/sample"]
    assert samples[99]["u_v"] == 4.0 and samples[-1]["u_v"] == 0.0
    stopped = [e["message"] for e in topics["/tank/event"] if e["message"].startswith("STOPPED")]
    assert len(stopped) == 1 and stopped[0].endswith("output 0 V")


def test_a_session_keeps_every_safety_check(lab: Path) -> None:
    # An open wire at 20 s: the sensor check trips the loop, 0 V, whatever the body sets.
    with tankctl.open_rig(
        "sim", speed="max", log=str(lab / "hh.mcap"), faults=["open_wire@20"]
    ) as rig:
        modes = [(t, rig.mode) for t in rig.clock(400) if rig.set_output_v(5.0) is None]
    assert rig.result is not None and rig.result.trips == 1 and rig.result.exit_code == 1
    data = rig.read()
    tripped = data["mode"] == "TRIPPED"
    assert tripped.any() and (data["u_v"][tripped] == 0.0).all()
    assert any(m == "TRIPPED" for _, m in modes)
    assert data["t_s"][tripped][0] == pytest.approx(20.0, abs=0.5)
    read_validated(lab / "hh.mcap")


def test_a_session_outside_its_with_block_says_how_to_open_it() -> None:
    rig = tankctl.open_rig("sim", speed="max")
    with pytest.raises(TankctlError, match=r"with tankctl\.open_rig"):
        rig.level_pct()


def test_run_refuses_bad_input_before_the_rig_opens(lab: Path) -> None:
    with pytest.raises(UsageError, match=r"--setpoint: .*got 120"):
        tankctl.run(setpoint_pct=120, speed="max", duration_s=10)
    with pytest.raises(TankctlError, match=r"no rig named 'nosuch'.*rigs there: lab-tank, sim"):
        tankctl.run(rig="nosuch", setpoint_pct=40, speed="max", duration_s=10)
    assert not (lab / "runs").exists()


def test_export_writes_every_sample_as_csv_and_parquet(lab: Path) -> None:
    run = tankctl.run(setpoint_pct=40, speed="max", duration_s=30, log=str(lab / "r.mcap"))
    read_validated(lab / "r.mcap")
    assert tankctl.export_run(run.path, lab / "r.csv") == len(run) == 301
    with open(lab / "r.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 301
    assert float(rows[-1]["level_pct"]) == pytest.approx(run["level_pct"][-1])
    assert rows[0]["mode"] == "AUTO"
    pd = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    from tankctl.cli.main import main

    assert main(["export", str(run.path), "--parquet"]) == 0
    table = pd.read_parquet(lab / "r.parquet")
    assert list(table["u_v"]) == list(run["u_v"])
    with pytest.raises(UsageError, match="exists"):
        tankctl.export_run(run.path, lab / "r.csv")


def test_parquet_without_pyarrow_is_one_line_and_exit_2(
    lab: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tankctl.run(setpoint_pct=40, speed="max", duration_s=1, log=str(lab / "r.mcap"))
    read_validated(run.path)
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import fails as if not installed
    from tankctl.cli.main import main

    assert main(["export", str(run.path), "--parquet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["tankctl export: --parquet needs pandas and pyarrow: pip install "
                   "'tankctl[data]' (or use --csv)"]  # fmt: skip
    assert not (lab / "r.parquet").exists()


def test_import_tankctl_is_cheap_and_every_exported_name_resolves() -> None:
    code = (
        "import sys, tankctl; heavy = [m for m in ('numpy', 'yaml', 'tankctl.api', "
        "'tankctl.runtime.loop') if m in sys.modules]; print(heavy)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    for name in tankctl.__all__:
        assert getattr(tankctl, name) is not None
    with pytest.raises(AttributeError):
        tankctl.nosuch  # noqa: B018


def test_run_result_metrics_are_analyze_s(lab: Path) -> None:
    from tankctl.analysis.steps import analyze_run, to_json
    from tankctl.log.read import read_run

    run = tankctl.run(setpoint_pct=40, speed="max", duration_s=200, log=str(lab / "m.mcap"))
    assert to_json([run.metrics]) == to_json([analyze_run(read_run(lab / "m.mcap"))])
    assert "IAE" in run.summary()
    assert math.isfinite(run.metrics.errors.iae_v_s)
