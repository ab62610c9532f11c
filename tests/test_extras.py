"""Each optional feature, without its packages, says in one line which extra brings them
(pyproject.toml: plot, tune, foxglove, data, notebook)."""

from __future__ import annotations

import io
import sys
from pathlib import Path

import pytest
from mcap_check import read_validated

import tankctl
from tankctl.cli.main import main
from tankctl.core.errors import UsageError


def without(monkeypatch: pytest.MonkeyPatch, *packages: str) -> None:
    """Imports of ``packages`` (and their submodules) fail as if not installed."""
    for name in list(sys.modules):
        if name.split(".")[0] in packages:
            monkeypatch.setitem(sys.modules, name, None)
    for name in packages:
        monkeypatch.setitem(sys.modules, name, None)


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("extras") / "r.mcap"
    tankctl.run(setpoint_pct=40, speed="max", duration_s=5, log=path)
    read_validated(path)
    return path


def test_to_pandas_names_the_data_extra(log: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    run = tankctl.read_run(log)
    without(monkeypatch, "pandas")
    with pytest.raises(
        UsageError, match=r"^to_pandas needs pandas: pip install 'tankctl\[data\]'$"
    ):
        run.to_pandas()


@pytest.mark.parametrize(
    ("packages", "argv", "line"),
    [
        (("pyarrow",), ["export", "{log}", "--parquet", "-o", "{tmp}/r.parquet"],
         "tankctl export: --parquet needs pandas and pyarrow: pip install 'tankctl[data]' "
         "(or use --csv)"),
        (("matplotlib",), ["plot", "{log}", "-o", "{tmp}/r.png"],
         "tankctl plot: plotting needs matplotlib: pip install 'tankctl[plot]' "
         "(or pip install matplotlib)"),
        (("cma",), ["tune", "--budget", "2"],
         "tankctl tune: tune needs the cma package: pip install 'tankctl[tune]'"),
        (("foxglove",), ["run", "--speed", "max", "--setpoint", "40", "--duration", "1",
                         "--foxglove", "8765", "--no-console", "--log", "{tmp}/f.mcap"],
         "tankctl run: --foxglove needs the foxglove-sdk package: pip install 'tankctl[foxglove]'"),
    ],
)  # fmt: skip
def test_a_command_without_its_extra_is_one_line_naming_it(
    log: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capfd: pytest.CaptureFixture[str],
    packages: tuple[str, ...],
    argv: list[str],
    line: str,
) -> None:
    without(monkeypatch, *packages)
    assert main([a.format(log=log, tmp=tmp_path) for a in argv]) == 2
    assert capfd.readouterr().err.strip().splitlines() == [line]
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # nothing written


def test_live_plot_s_figure_names_the_notebook_extra(
    log: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    without(monkeypatch, "matplotlib")
    plot = tankctl.live_plot(log, display="text", out=io.StringIO())
    assert plot.end is not None and plot.end.kind == "finished"  # text needs no matplotlib
    with pytest.raises(UsageError, match=r"pip install 'tankctl\[notebook\]'$"):
        plot.figure()
    with pytest.raises(UsageError, match=r"pip install 'tankctl\[notebook\]'$"):
        tankctl.live_plot(log, display="notebook")
