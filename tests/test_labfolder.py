"""The search order (lab folder, user config folder, shipped defaults), ``tankctl
paths`` and ``tankctl init`` in a clone (tests/test_package.py does it installed)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tankctl.cli.main import main
from tankctl.config import load_rig
from tankctl.config.files import labelled_roots, shipped_dir

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def empty(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    monkeypatch.setenv("TANKCTL_HOME", str(tmp_path / "user"))
    monkeypatch.delenv("TANKCTL_RIG", raising=False)
    return work


def test_the_search_order_is_lab_folder_user_folder_shipped(empty: Path, tmp_path: Path) -> None:
    roots = labelled_roots()
    assert [r.path for r in roots] == [empty, tmp_path / "user", shipped_dir()]
    assert shipped_dir() == ROOT  # a clone: its own hardware/ and config/
    assert load_rig("sim")[1] == ROOT / "hardware" / "sim.yaml"
    user = tmp_path / "user" / "hardware"
    user.mkdir(parents=True)
    (user / "sim.yaml").write_text((ROOT / "hardware" / "sim.yaml").read_text())
    assert load_rig("sim")[1] == user / "sim.yaml"
    (empty / "hardware").mkdir()
    (empty / "hardware" / "sim.yaml").write_text((ROOT / "hardware" / "sim.yaml").read_text())
    assert load_rig("sim")[1] == Path("hardware/sim.yaml").absolute()


def test_init_writes_an_editable_lab_folder_and_never_overwrites(
    empty: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["init", "lab"]) == 0
    lab = empty / "lab"
    for rel in ("hardware/lab-tank.yaml", "hardware/sim.yaml", "config/gains/paper.yaml",
                "config/profiles/paper.yaml", "config/models/eq29.yaml", "README.md"):  # fmt: skip
        assert (lab / rel).is_file(), rel
    assert (lab / "hardware" / "sim.yaml").read_text() == (ROOT / "hardware/sim.yaml").read_text()
    assert not (lab / "config" / "run.yaml").exists()
    assert "cd lab && tankctl check --rig sim" in capsys.readouterr().out
    (lab / "hardware" / "sim.yaml").write_text("edited")
    assert main(["init", "lab"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists already" in err[0] and "nothing written" in err[0]
    assert (lab / "hardware" / "sim.yaml").read_text() == "edited"


def test_paths_prints_the_order_what_each_holds_and_where_runs_go(
    empty: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["paths"]) == 0
    out = capsys.readouterr().out
    lab_at = out.index("1. lab folder (current directory)")
    user_at = out.index("2. $TANKCTL_HOME")
    shipped_at = out.index("3. shipped defaults")
    assert lab_at < user_at < shipped_at
    assert "rigs: lab-tank, sim" in out[shipped_at:]
    assert "(does not exist)" in out[user_at:shipped_at]
    assert f"Runs are written to: {empty / 'runs'}" in out


def test_a_missing_profile_names_the_folders_and_the_profiles_that_exist(
    empty: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", "--profile", "nosuch", "--no-supervisor"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "no profile named 'nosuch'" in line
    assert "looked in ./config/profiles" in line
    assert "profiles there: paper, paper-load, paper-ramp, paper-robust" in line


def test_log_dir_puts_the_run_where_asked(empty: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["run", "--setpoint", "40", "--speed", "max", "--duration", "2", "--no-console"]
    assert main([*args, "--no-supervisor", "--log-dir", "elsewhere"]) == 0
    from mcap_check import read_validated

    (log,) = (empty / "elsewhere").glob("*.mcap")
    read_validated(log)
    assert not (empty / "runs").exists()
    assert f"tankctl plot {Path('elsewhere') / log.name}" in capsys.readouterr().out
