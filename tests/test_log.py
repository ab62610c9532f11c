"""The MCAP run log, read back with the standard mcap reader and validated (docs/log-format.md)."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap_check import attachments, metadata, read_validated

from tankctl.config import FaultSpec
from tankctl.laws.base import TERM_FIELDS
from tankctl.log.read import read_run
from tankctl.log.schema import SAMPLE_FIELDS
from tankctl.runtime.assembly import build_runtime
from tankctl.runtime.clock import VirtualClock
from tankctl.runtime.lockstep import sim_plan


def run_logged(tmp_path: Path, **kw: object) -> Path:
    plan = sim_plan(**kw)  # type: ignore[arg-type]
    plan.log_path = tmp_path / "run.mcap"
    runtime, _ = build_runtime(plan, clock=VirtualClock())
    result = runtime.run()
    assert result.exit_code in (0, 1)
    return plan.log_path


def test_every_cycle_is_one_valid_sample(tmp_path: Path) -> None:
    path = run_logged(tmp_path, setpoint_pct=40.0, duration_s=120.0)
    topics = read_validated(path)
    samples = topics["/tank/sample"]
    assert len(samples) == 1201
    assert [s["k"] for s in samples] == list(range(1201))
    # The law's terms are optional: present only where the law has them.
    assert set(SAMPLE_FIELDS) - set(TERM_FIELDS) <= set(samples[0]) <= set(SAMPLE_FIELDS)
    assert all(0.0 <= s["u_v"] <= 5.0 for s in samples)
    stats = topics["/tank/stats"]
    assert 119 <= len(stats) <= 121  # once a second of run time
    assert all(st["dropped"] == 0 and st["misses"] == 0 for st in stats)
    kinds = [e["kind"] for e in topics["/tank/event"]]
    assert kinds[0] == "run" and kinds[-1] == "mode"


def test_log_time_is_the_deadline_on_the_wall_clock(tmp_path: Path) -> None:
    path = run_logged(tmp_path, setpoint_pct=40.0, duration_s=5.0)
    with open(path, "rb") as f:
        times = [
            m.log_time for _, ch, m in make_reader(f).iter_messages() if ch.topic == "/tank/sample"
        ]
    steps = {b - a for a, b in itertools.pairwise(times)}
    assert steps == {100_000_000}


def test_metadata_and_resolved_config(tmp_path: Path) -> None:
    path = run_logged(tmp_path, setpoint_pct=40.0, duration_s=2.0, controller="pid")
    run = metadata(path)["run"]
    for key in (
        "tankctl_version",
        "git_commit",
        "controller",
        "gains",
        "backend",
        "rig",
        "period_s",
        "profile",
        "host",
        "start_utc",
    ):
        assert key in run
    assert run["controller"] == "pid" and run["backend"] == "sim"
    assert json.loads(run["gains_values"])["kp"] > 0
    config = yaml.safe_load(attachments(path)["config.yaml"])
    assert config["run"]["controller"] == "pid"
    assert config["rig"]["hardware"]["plant"]["model"] == "fopdt"


def test_nan_values_are_left_out_and_validate(tmp_path: Path) -> None:
    path = run_logged(
        tmp_path, setpoint_pct=40.0, duration_s=20.0, faults=[FaultSpec(kind="nan", t_s=10.0)]
    )
    samples = read_validated(path)["/tank/sample"]
    bad = [s for s in samples if s["t_s"] >= 10.0]
    assert bad
    assert all("ai_raw_v" not in s and s["u_v"] == 0.0 and s["mode"] == "TRIPPED" for s in bad)


def test_read_run_gives_columns(tmp_path: Path) -> None:
    path = run_logged(tmp_path, setpoint_pct=40.0, duration_s=10.0)
    data = read_run(path)
    assert data.complete
    assert len(data) == 101
    assert data.samples["k"][-1] == 100
    assert data.run["controller"] == "ntsmc"
    assert data.config is not None


def test_refuses_to_overwrite(tmp_path: Path) -> None:
    from tankctl.core.errors import LogPathError
    from tankctl.log.writer import RunLog

    p = tmp_path / "x.mcap"
    p.write_bytes(b"")
    with pytest.raises(LogPathError, match="already exists"):
        RunLog(p, library="test")


def test_read_run_of_a_cut_file_keeps_every_complete_chunk(tmp_path: Path) -> None:
    path = run_logged(tmp_path, setpoint_pct=40.0, duration_s=1200.0)  # 3 chunks of 4096
    whole = read_run(path)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])  # the summary and part of the data are gone
    part = read_run(cut)
    assert not part.complete
    assert 0 < len(part) < len(whole)
    n = len(part)
    assert list(part.samples["k"]) == list(whole.samples["k"][:n])
    assert part.run == whole.run  # metadata precedes the data


@pytest.mark.parametrize(
    ("law", "parts"),
    [("ntsmc", ("u_ff_v", "u_eq_v", "u_sw_v")), ("pid", ("u_p_v", "u_i_v", "u_d_v"))],
)
def test_the_laws_terms_are_logged_and_add_up(
    tmp_path: Path, law: str, parts: tuple[str, ...]
) -> None:
    """docs/log-format.md: the optional term fields of /tank/sample sum to u_unclamped_v."""
    path = run_logged(tmp_path, setpoint_pct=40.0, duration_s=60.0, controller=law, gains="default")
    samples = read_validated(path)["/tank/sample"]
    auto = [s for s in samples if s["mode"] == "AUTO" and "u_unclamped_v" in s]
    assert len(auto) > 500
    for s in auto:
        total = sum(s[name] for name in parts if name in s)
        assert total == pytest.approx(s["u_unclamped_v"], abs=1e-9 * max(1.0, abs(total)))
    absent = set(TERM_FIELDS) - set(parts) - {"r_ref_v"}
    assert not any(name in s for s in auto for name in absent)
    if law == "ntsmc":  # the default's reference model: its output is the law's setpoint
        assert all("r_ref_v" in s for s in auto)
