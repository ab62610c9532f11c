"""analyze, compare and plot on real (lock-step) run logs, as a user runs them."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from logged import run_logged
from mcap_check import read_validated

from tankctl.cli import main as cli


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("logs")
    out = {}
    for name, law, gains in (("ntsmc", "ntsmc", "tuned"), ("paper", "smc", "paper")):
        path, result = run_logged(root / f"{name}.mcap", controller=law, gains=gains,
                                  profile="paper")  # fmt: skip
        assert result.exit_code == 0
        read_validated(path)  # a finished, schema-valid log
        out[name] = path
    return out


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_analyze_json_finds_the_protocol(
    logs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(capsys, "analyze", str(logs["ntsmc"]), "--json")
    assert code == 0
    doc = json.loads(out)
    assert [(s["t_step_s"], s["target_pct"]) for s in doc["steps"]] == [(0.0, 40.0), (600.0, 50.0)]
    first, second = doc["steps"]
    assert first["level_at_step_pct"] == pytest.approx(0.0, abs=0.2)
    assert second["level_at_step_pct"] == pytest.approx(40.0, abs=0.3)  # from 40, not 0
    assert second["band_pct"] == pytest.approx(0.2, abs=0.01)
    assert 0 < first["rise_time_s"] < 60 and first["settling_time_s"] is not None
    assert [d["t_start_s"] for d in doc["disturbances"]] == [800.0]  # from the log's config
    assert 40.0 < doc["errors"]["iae_v_s"] < 70.0  # docs/laws.md: ≈ 50 V·s, the floor is ≈ 43
    assert doc["errors"]["duration_s"] == pytest.approx(1000.0)
    assert doc["chattering"]["window_start_s"] == 500.0
    assert doc["timing"]["misses"] == 0 and doc["timing"]["dropped"] == 0
    assert doc["info"]["controller"] == "ntsmc" and doc["info"]["gains"] == "tuned"


def test_analyze_table_and_a_limit_cycle_that_never_settles(
    logs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(capsys, "analyze", str(logs["paper"]))
    assert code == 0
    assert "not settled" in out and "IAE" in out and "±2 %" in out  # the band is stated
    code, out, _ = run(capsys, "analyze", str(logs["paper"]), "--json")
    doc = json.loads(out)
    assert all(s["settling_time_s"] is None for s in doc["steps"])
    assert doc["chattering"]["amplitude_v"] == pytest.approx(2.5)  # rail to rail


def test_analyze_flags_change_the_definitions(
    logs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    _, out, _ = run(capsys, "analyze", str(logs["ntsmc"]), "--json", "--band", "5",
                    "--disturbance", "850:5")  # fmt: skip
    doc = json.loads(out)
    assert doc["steps"][0]["band_pct"] == pytest.approx(2.0, abs=0.02)
    assert doc["options"]["band_frac"] == 0.05
    assert [d["t_start_s"] for d in doc["disturbances"]] == [850.0]


def test_compare_side_by_side(logs: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "compare", str(logs["ntsmc"]), str(logs["paper"]))
    assert code == 0
    assert "ntsmc (tuned)" in out and "smc (paper)" in out and "step 2 settling" in out
    row = next(line for line in out.splitlines() if "step 1 settling" in line)
    assert "not settled" in row and " s (±0.80 %)" in row  # one row, both runs
    code, out, _ = run(capsys, "compare", str(logs["ntsmc"]), str(logs["paper"]), "--json")
    docs = json.loads(out)
    assert [d["info"]["controller"] for d in docs] == ["ntsmc", "smc"]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["analyze", "nope.mcap"], "no such log"),
        (["analyze", "LOG", "--band", "0"], "--band"),
        (["analyze", "LOG", "--smooth", "nan"], "--smooth"),
        (["analyze", "LOG", "--disturbance", "x"], "--disturbance"),
        (["compare", "LOG", "nope.mcap"], "no such log"),
        (["plot", "LOG", "-o", "/nonexistent/dir/x.png"], "does not exist"),
        (["plot", "LOG", "-o", "x.jpg"], ".png, .svg or .pdf"),
    ],
)
def test_bad_input_is_one_line(
    logs: dict[str, Path], capsys: pytest.CaptureFixture[str], argv: list[str], needle: str
) -> None:
    argv = [str(logs["ntsmc"]) if a == "LOG" else a for a in argv]
    code, _, err = run(capsys, *argv)
    assert code in (1, 2) and needle in err and len(err.strip().splitlines()) == 1


def test_a_file_that_is_not_mcap(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file")
    code, _, err = run(capsys, "analyze", str(bad))
    assert code == 2 and "not a readable MCAP log" in err and len(err.strip().splitlines()) == 1


def test_plot_overlays_runs_as_png(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("matplotlib")
    out_png = tmp_path / "both.png"
    code, out, _ = run(capsys, "plot", str(logs["ntsmc"]), str(logs["paper"]), "-o", str(out_png),
                       "--from", "500", "--to", "900")  # fmt: skip
    assert code == 0 and str(out_png) in out
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out_png.stat().st_size > 20_000


@pytest.mark.parametrize(("suffix", "magic"), [(".svg", b"<?xml"), (".pdf", b"%PDF-")])
def test_plot_writes_vectors_titled_from_the_log(
    logs: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    suffix: str,
    magic: bytes,
) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / f"ntsmc{suffix}"
    code, printed, _ = run(capsys, "plot", str(logs["ntsmc"]), "-o", str(out))
    assert code == 0 and str(out) in printed
    data = out.read_bytes()
    assert data.startswith(magic) and len(data) > 20_000
    if suffix == ".svg":  # text kept as text: the title, marks and units can be searched
        text = data.decode()
        needles = ("NTSMC (tuned)", "plant sim", "UTC", "r → 50 %", "disturbance +1.2 %")
        needles += ("error e = r − θ (%)", "sliding surface s (V/s)", "steady state")
        for needle in needles:
            assert needle in text, needle


def test_plot_components_draws_the_laws_terms(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "terms.svg"
    code, printed, _ = run(capsys, "plot", str(logs["ntsmc"]), "--components", "-o", str(out))
    assert code == 0 and str(out) in printed
    text = out.read_text()
    for needle in ("equivalent control", "switching term"):
        assert needle in text, needle
    plain = tmp_path / "plain.svg"
    assert run(capsys, "plot", str(logs["ntsmc"]), "-o", str(plain))[0] == 0
    assert "switching term" not in plain.read_text()


def test_figure_metadata_from_the_log(logs: dict[str, Path]) -> None:
    from tankctl.analysis.figure import from_log
    from tankctl.analysis.plot import title_of, zoom_window
    from tankctl.log.read import read_run

    run = from_log(read_run(logs["paper"]))
    assert (run.law, run.gains, run.label) == ("smc", "paper", "SMC (paper)")
    assert run.steps == [(0.0, 40.0), (600.0, 50.0)]
    assert run.disturbances == [(800.0, 10.0, 1.2)]
    assert run.plant.startswith("sim ") and run.date.endswith(" UTC")
    assert zoom_window(run) == (700.0, 800.0)  # the last 100 s before the disturbance
    title = title_of([run])
    assert title.startswith("SMC (paper) · plant sim ") and "paper.mcap" in title


def test_plot_without_matplotlib_is_one_clear_line(
    logs: dict[str, Path], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    code, _, err = run(capsys, "plot", str(logs["ntsmc"]))
    assert code == 2
    assert err.strip() == (
        "tankctl plot: plotting needs matplotlib: pip install 'tankctl[plot]' "
        "(or pip install matplotlib)"
    )


def test_help_stays_light() -> None:
    """The new commands register without importing numpy, mcap or matplotlib."""
    code = (
        "import sys, tankctl.cli.main as c; c.build_parser(); "
        "print(sorted(m for m in ('numpy', 'matplotlib', 'mcap') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    assert set(cli.COMMANDS) >= {"analyze", "compare", "plot", "identify", "reproduce", "replay"}


def test_a_reader_that_leaves_early_gets_no_traceback(
    logs: dict[str, Path], tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    """`tankctl replay RUN | head -1`: the pipe closes before the output is written."""
    proc = subprocess.Popen(
        [*tankctl_cmd, "replay", str(logs["ntsmc"])],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=subprocess_env,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 1
    assert "Traceback" not in err


def test_a_killed_log_is_analyzed_from_its_complete_chunks(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A writer killed mid-chunk leaves no summary and a partial last record."""
    from tankctl.log.read import read_run

    whole = logs["ntsmc"].read_bytes()
    cut = tmp_path / "killed.mcap"
    cut.write_bytes(whole[: len(whole) * 6 // 10])
    data = read_run(cut)
    assert not data.complete and data.config is not None and data.run["controller"] == "ntsmc"
    n = len(data)
    assert 1000 < n < 10001
    assert list(data.samples["k"]) == list(range(n))  # every complete chunk, in order
    code, out, _ = run(capsys, "analyze", str(cut))
    assert code == 0 and "log was not finished" in out
    code, out, _ = run(capsys, "replay", str(cut))
    assert code == 0 and "MATCH" in out
