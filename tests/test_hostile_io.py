"""Hostile file-system situations (issue 25, D6, D10, D14): a full disk under
``export``, ``-o -``, two runs on one ``--sim-ao`` register at once, the start of a
run with a full log file system, an unwritable stdout, a deleted working folder and
a path component too long. Each is one line and leaves nothing half-made.

Disk-full cases use a real full file system (a small tmpfs: ``small_fs``), skipped
with the reason where it cannot be mounted."""

from __future__ import annotations

import contextlib
import csv
import io
import os
import subprocess
import sys
from pathlib import Path

import pytest
from mcap_check import read_validated
from small_fs import fill, small_fs

import tankctl
from tankctl.core.errors import TankctlError, UsageError


@pytest.fixture
def lab(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    from conftest import ROOT

    monkeypatch.setenv("TANKCTL_HOME", str(ROOT))
    monkeypatch.delenv("TANKCTL_RIG", raising=False)
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture
def run_log(lab: Path) -> Path:
    run = tankctl.run(setpoint_pct=40, speed="max", duration_s=60, log=str(lab / "r.mcap"))
    read_validated(run.path)
    return Path(run.path)


# --- export (D14) -----------------------------------------------------------------------------


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_export_onto_a_full_disk_leaves_nothing_and_the_next_export_works(
    run_log: Path, tmp_path: Path, fmt: str
) -> None:
    if fmt == "parquet":
        pytest.importorskip("pandas")
        pytest.importorskip("pyarrow")
    with small_fs(tmp_path, "256k") as fs:
        fill(fs, leave_bytes=8 * 1024)  # the table is ~100 KiB
        out = fs / f"r.{fmt}"
        with pytest.raises(TankctlError, match=r"cannot write: No space left on device"):
            tankctl.export_run(run_log, out, fmt)
        assert sorted(p.name for p in fs.iterdir()) == ["filler"]  # no partial, no temp
        (fs / "filler").unlink()
        assert tankctl.export_run(run_log, out, fmt) == 601  # not refused by a stub
        assert sorted(p.name for p in fs.iterdir()) == [out.name]


def test_export_to_stdout(run_log: Path, lab: Path, tankctl_cmd: list[str]) -> None:
    env = {**os.environ}
    out = subprocess.run(
        [*tankctl_cmd, "export", str(run_log), "-o", "-"], capture_output=True, env=env,
        timeout=60, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader(io.StringIO(out.stdout.decode())))
    assert len(rows) == 601 and rows[0]["mode"] == "AUTO"
    assert b"601 samples to standard output" in out.stderr
    assert not (lab / "-").exists()


def test_export_to_a_full_stdout_is_one_line(run_log: Path, tankctl_cmd: list[str]) -> None:
    with open("/dev/full", "wb") as full:
        out = subprocess.run(
            [*tankctl_cmd, "export", str(run_log), "-o", "-"], stdout=full,
            stderr=subprocess.PIPE, text=True, timeout=60, check=False,
        )  # fmt: skip
    assert out.returncode == 1
    assert out.stderr.strip().splitlines() == [
        "tankctl export: standard output: cannot write: No space left on device"
    ]


def test_export_never_replaces_a_file_that_appeared_meanwhile(
    run_log: Path, lab: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tankctl.api import export

    target = lab / "r.csv"
    real = export._write

    def racing(*args: object) -> None:
        real(*args)  # type: ignore[arg-type]
        target.write_text("someone else's\n")

    monkeypatch.setattr(export, "_write", racing)
    with pytest.raises(UsageError, match="already exists"):
        tankctl.export_run(run_log, target)
    assert target.read_text() == "someone else's\n"
    assert [p.name for p in lab.iterdir() if p.name.startswith(".r.csv")] == []


# --- --sim-ao (D6) ----------------------------------------------------------------------------


def test_runs_started_at_once_on_one_new_register_run_one_at_a_time(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    """Four runs started together on one register that does not exist yet: exactly one
    runs, the others are one line and exit 2 (the lock is taken before the check and held
    for the run: a real-time run of 4 s outlasts the others' start-up)."""
    reg = tmp_path / "ao.reg"
    procs = [
        subprocess.Popen(
            [
                *tankctl_cmd,
                "run",
                "--setpoint",
                "40",
                "--period",
                "0.05",
                "--duration",
                "4",
                "--no-console",
                "--log",
                str(tmp_path / f"r{i}.mcap"),
                "--sim-ao",
                str(reg),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=subprocess_env,
        )
        for i in range(4)
    ]
    results = [(*p.communicate(timeout=120), p.returncode) for p in procs]
    codes = sorted(code for _, _, code in results)
    assert codes == [0, 2, 2, 2], results
    for _, err, code in results:
        if code == 2:
            assert err.strip() == f"tankctl run: --sim-ao {reg}: in use by another run"
    ran = next(i for i, (_, _, code) in enumerate(results) if code == 0)
    read_validated(tmp_path / f"r{ran}.mcap")
    assert sorted(p.name for p in tmp_path.glob("r*.mcap")) == [f"r{ran}.mcap"]


def test_a_held_register_refuses_a_second_run(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    from tankctl.hal.sim.register import RegisterClaim

    reg = tmp_path / "ao.reg"
    claim = RegisterClaim(reg)  # another run holds it (this process)
    try:
        out = subprocess.run(
            [*tankctl_cmd, "run", "--setpoint", "40", "--speed", "max", "--duration", "5",
             "--no-console", "--log", str(tmp_path / "r.mcap"), "--sim-ao", str(reg)],
            capture_output=True, text=True, env=subprocess_env, timeout=60, check=False,
        )  # fmt: skip
    finally:
        claim.close()
    assert out.returncode == 2
    assert out.stderr.strip() == f"tankctl run: --sim-ao {reg}: in use by another run"
    assert not (tmp_path / "r.mcap").exists()  # refused before the log
    out = subprocess.run(
        [*tankctl_cmd, "run", "--setpoint", "40", "--speed", "max", "--duration", "5",
         "--no-console", "--log", str(tmp_path / "r.mcap"), "--sim-ao", str(reg)],
        capture_output=True, text=True, env=subprocess_env, timeout=60, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr  # released: the next run takes it
    read_validated(tmp_path / "r.mcap")


if sys.platform == "win32":  # pragma: no cover
    pytestmark = pytest.mark.skip(reason="POSIX file-system cases")


# --- I/O failures at start (D10): one line, the rig never opened, nothing left ----------------


def _run(
    cmd: list[str], env: dict[str, str], *args: str, **kw: object
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*cmd, *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        check=False,
        **kw,  # type: ignore[arg-type]
    )


def _never_opened(reg: Path) -> None:
    from tankctl.hal.sim.register import RegisterError, read_register

    with contextlib.suppress(RegisterError):  # not even created: nothing was opened
        assert read_register(reg).writes == 0  # the rig's open writes 0 V once


RUN = ("run", "--setpoint", "40", "--duration", "2", "--no-console")


@pytest.mark.parametrize("speed", ["max", "1"])
@pytest.mark.parametrize("room_kib", [0, 6])
def test_a_full_log_file_system_at_start_is_one_line_and_no_stub(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str], speed: str,
    room_kib: int,
) -> None:  # fmt: skip
    reg = tmp_path / "ao.reg"
    with small_fs(tmp_path) as fs:
        fill(fs, leave_bytes=room_kib * 1024)  # none, or less than the header and config
        log = fs / "run.mcap"
        out = _run(tankctl_cmd, subprocess_env, *RUN, "--speed", speed, "--log", str(log),
                   "--sim-ao", str(reg))  # fmt: skip
        assert out.returncode == 2, out.stderr
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("tankctl run: "), out.stderr
        assert str(log) in lines[0] and "No space left on device" in lines[0]
        assert sorted(p.name for p in fs.iterdir()) == ["filler"]  # no stub .mcap
    _never_opened(reg)


def test_an_unwritable_stdout_is_one_line(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    reg, log = tmp_path / "ao.reg", tmp_path / "run.mcap"
    with open("/dev/full", "w") as full:
        out = subprocess.run(
            [*tankctl_cmd, *RUN, "--speed", "1", "--log", str(log), "--sim-ao", str(reg)],
            stdout=full, stderr=subprocess.PIPE, text=True, env=subprocess_env, timeout=120,
            check=False,
        )  # fmt: skip
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "tankctl run: standard output: cannot write: No space left on device"
    ]
    assert not log.exists()
    _never_opened(reg)


def test_a_deleted_working_folder_is_one_line(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    gone = tmp_path / "gone"
    gone.mkdir()
    reg = tmp_path / "ao.reg"
    cmd = [*tankctl_cmd, *RUN, "--speed", "max", "--sim-ao", str(reg)]
    script = (
        f"import os, subprocess, sys; os.chdir({str(gone)!r}); os.rmdir({str(gone)!r}); "
        f"sys.exit(subprocess.call({cmd!r}))"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=subprocess_env,
        timeout=120, check=False,
    )  # fmt: skip
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "tankctl run: the working folder no longer exists (deleted?): cd to a folder that does"
    ]
    _never_opened(reg)


def test_init_with_a_name_too_long_is_one_line(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    name = "a" * 300
    out = _run(tankctl_cmd, subprocess_env, "init", name, cwd=tmp_path)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tankctl init: aaaa")
    assert "a path component is longer than the file system takes (255 bytes)" in lines[0]
    assert list(tmp_path.iterdir()) == []
