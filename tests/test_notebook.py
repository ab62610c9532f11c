"""examples/*.ipynb run top to bottom in a real Jupyter kernel (nbclient), in an empty
folder, so the examples never rot."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap_check import read_validated

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "examples").glob("*.ipynb"))
LOGS = {
    # notebook: (logs it writes, samples each, None: not fixed — a real-time run)
    "two-laws.ipynb": (2, 3001),
    "live-run.ipynb": (1, None),
    "commissioning.ipynb": (4, 3001),  # the staircase, then three runs of 300 s
}
STAIRCASE = {"staircase.mcap": 10963}
"""Logs whose length is their own: identify's staircase ends when its last step settles
(lock-step on sim-real with its seed: deterministic)."""


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_the_notebook_runs(path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("TANKCTL_HOME", str(tmp_path / "no-user-config"))
    monkeypatch.delenv("TANKCTL_RIG", raising=False)
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()  # raises CellExecutionError, with the cell and its traceback
    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.get("outputs", [])]
    assert any(o.get("output_type") == "display_data" and "image/png" in o.get("data", {})
               for o in outputs)  # fmt: skip
    logs = sorted((tmp_path / "runs").glob("*.mcap"))
    count, samples = LOGS[path.name]
    assert len(logs) == count
    for log in logs:
        n = len(read_validated(log)["/tank/sample"])
        expected = STAIRCASE.get(log.name, samples)
        assert n == expected or (expected is None and n > 100), log.name


def test_there_is_a_notebook() -> None:
    assert NOTEBOOKS, "examples/ has no notebook"
    assert {p.name for p in NOTEBOOKS} == set(LOGS)
