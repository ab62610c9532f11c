"""Shared fixtures. Hardware tests are opt-in: ``pytest --hardware``.

Hypothesis is derandomised by default (profile ``default``: the same examples on every
run, no example database), so ``pytest -q`` twice gives the same result. The search for
new counterexamples is its own, explicitly random job (docs/install.md):
``pytest -q --hypothesis-profile=random -m 'not slow' tests/`` (or
``HYPOTHESIS_PROFILE=random``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from hypothesis import settings

ROOT = Path(__file__).resolve().parent.parent


settings.register_profile("default", derandomize=True, database=None, print_blob=True)
settings.register_profile(
    "random", derandomize=False, database=None, max_examples=2000, print_blob=True
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


def pytest_xdist_auto_num_workers(config: pytest.Config) -> int:
    """``-n auto``: one worker more than the cores. Part of the suite waits on real
    time (supervised runs, the console in tmux, signal and relay timeouts) and leaves
    its core idle; a third worker on 2 cores fills that (the suite's wall time on the
    2-core VM: 686 s with 2 workers, 616 s with 3)."""
    return (os.cpu_count() or 1) + 1


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--hardware",
        action="store_true",
        default=False,
        help="run tests that need the NI-DAQmx driver and a real or NI MAX simulated device",
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--hardware"):
        return
    skip = pytest.mark.skip(reason="needs NI-DAQmx and a device: run with --hardware")
    for item in items:
        if "hardware" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def tankctl_cmd() -> list[str]:
    """The installed console script's interpreter, so subprocess runs use this checkout."""
    return [sys.executable, "-m", "tankctl"]


@pytest.fixture
def subprocess_env() -> dict[str, str]:
    env = dict(os.environ)
    env["TANKCTL_HOME"] = str(ROOT)
    env.pop("TANKCTL_RIG", None)
    # pytest-xdist workers export the controller's terminal size (COLUMNS=80, LINES=24);
    # a console in a tmux pane must size itself from the pane, as it does for a user.
    env.pop("COLUMNS", None)
    env.pop("LINES", None)
    return env


@pytest.fixture
def load_tolerant_config(tmp_path: Path) -> Path:
    """The shipped run config with ``max_consecutive_misses`` raised to 1000, for real-time
    tests about what a run shows (lateness, the console), not about the miss trip: on a
    shared, loaded host ten late cycles in a row happen, and a trip would hide what the
    test looks at. The trip itself is tested on the virtual clock (tests/test_runtime.py,
    tests/test_fault_matrix.py)."""
    text = (ROOT / "config" / "run.yaml").read_text()
    path = tmp_path / "run-load-tolerant.yaml"
    path.write_text(text.replace("max_consecutive_misses: 10", "max_consecutive_misses: 1000"))
    assert "max_consecutive_misses: 1000" in path.read_text()
    return path
