"""The log file truncated or deleted mid-run (issue 25, D13): the writer sees it at its
next flush, the loop stops at 0 V with one clear reason and exit 1; a truncated file's
later chunks are rescued by ``tankctl log recover`` and read by ``analyze`` with one
line saying the start is gone. Every MCAP file is read back with the standard reader."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest
from mcap_check import read_validated

from tankctl.hal.sim.register import read_register
from tankctl.log.read import read_run
from tankctl.log.recover import recover
from tankctl.log.writer import Publisher, RunLog

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX file semantics")


def _start(
    tmp_path: Path, cmd: list[str], env: dict[str, str]
) -> tuple[subprocess.Popen[str], Path, Path]:
    log, reg = tmp_path / "run.mcap", tmp_path / "ao.reg"
    proc = subprocess.Popen(
        [*cmd, "run", "--period", "0.05", "--setpoint", "40", "--no-console",
         "--log", str(log), "--sim-ao", str(reg)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**env, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip
    assert proc.stdout is not None
    assert "SIMULATED TANK" in proc.stdout.readline()
    assert "level" in proc.stdout.readline()
    # A chunk of samples on disk, after the header the loop's process wrote: the writer
    # process may print its first status line before its first chunk (a late start).
    header = log.stat().st_size
    for _ in range(1000):
        if log.stat().st_size > header:
            break
        time.sleep(0.01)
    return proc, log, reg


def test_a_log_truncated_mid_run_stops_the_run_and_its_later_chunks_are_rescued(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    proc, log, reg = _start(tmp_path, tankctl_cmd, subprocess_env)
    with open(log, "r+b") as f:  # : > run.mcap
        f.truncate(0)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, (out, err)
    assert read_register(reg).u_v == 0.0
    ended = next(line for line in out.splitlines() if line.startswith("run ended"))
    assert f"the log file {log} was truncated" in ended
    assert "Traceback" not in err
    # analyze: one line says what is missing, the rest is read
    an = subprocess.run(
        [*tankctl_cmd, "analyze", str(log)], capture_output=True, text=True,
        env=subprocess_env, timeout=60,
    )  # fmt: skip
    lines = an.stderr.strip().splitlines()
    assert len(lines) == 1 and "its start is missing" in lines[0], an.stderr
    assert "log recover" in lines[0]
    fixed = tmp_path / "fixed.mcap"
    rec = subprocess.run(
        [*tankctl_cmd, "log", "recover", str(log), "-o", str(fixed)], capture_output=True,
        text=True, env=subprocess_env, timeout=60,
    )  # fmt: skip
    assert rec.returncode == 1, rec.stderr  # written; what the truncation took is lost
    assert (
        rec.stdout.startswith(f"recovered {log} → {fixed}") and "its start is missing" in rec.stdout
    )
    topics = read_validated(fixed)  # the standard reader takes the rescued file
    ks = [s["k"] for s in topics["/tank/sample"]]
    assert ks and ks == sorted(ks) and ks[0] > 0  # the samples after the truncation


def test_a_log_deleted_mid_run_stops_the_run(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    proc, log, reg = _start(tmp_path, tankctl_cmd, subprocess_env)
    log.unlink()
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, (out, err)
    assert read_register(reg).u_v == 0.0
    ended = next(line for line in out.splitlines() if line.startswith("run ended"))
    assert f"the log file {log} was deleted" in ended
    assert "Traceback" not in err
    assert f"log {log} (gone: deleted during the run)" in out


def _log_with_chunks(path: Path) -> Path:
    from test_accounting import sample

    pub = Publisher(
        RunLog(path, library="test"), wall0_ns=10**9, period_ns=10**8, capacity=4096,
        threaded=False,
    )  # fmt: skip
    for k in range(3000):  # three inline batches: three chunks
        pub.sample(sample(k))
    pub.close()
    read_validated(path)
    return path


@pytest.mark.parametrize("finished", [True, False])
def test_a_file_whose_start_is_zeros_is_read_from_its_first_whole_chunk(
    tmp_path: Path, finished: bool
) -> None:
    """What a truncation leaves when the writer goes on at its offset: zeros, then chunks
    (and the summary, if it finished). Hostile-corpus style: built from a good log."""
    from mcap.reader import make_reader

    src = _log_with_chunks(tmp_path / "good.mcap")
    data = bytearray(src.read_bytes())
    with open(src, "rb") as f:
        chunks = sorted(ci.chunk_start_offset for ci in make_reader(f).get_summary().chunk_indexes)  # type: ignore[union-attr]
    cut = chunks[1]  # the first chunk and everything before it are gone
    data[:cut] = bytes(cut)
    if not finished:
        data = data[: chunks[2] + 100]  # and the writer died in the third chunk
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    run = read_run(bad)
    assert run.damaged and "its start is missing" in "; ".join(run.problems)
    end = 3000 if finished else 2000  # the third chunk too, unless the writer died in it
    assert list(run.samples["k"]) == list(range(1000, end))  # from the second chunk, whole
    fixed = tmp_path / "fixed.mcap"
    report = recover(bad, fixed)
    assert report.samples == end - 1000
    topics = read_validated(fixed)
    assert [s["k"] for s in topics["/tank/sample"]] == list(range(1000, end))


def test_a_file_of_zeros_is_still_not_an_mcap_file(tmp_path: Path) -> None:
    from tankctl.core.errors import TankctlError

    bad = tmp_path / "zeros.mcap"
    bad.write_bytes(bytes(4096))
    with pytest.raises(TankctlError, match="not an MCAP file"):
        read_run(bad)
