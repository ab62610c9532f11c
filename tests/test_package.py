"""The package as a new user gets it: ``python -m build`` gives an sdist and a wheel
(built from that sdist), the wheel installs into a fresh venv and runs from an empty
folder with only its shipped files (docs/install.md).

Offline and fast: ``--no-isolation`` builds with this venv's setuptools, the wheel and
the sdist are installed ``--no-deps --no-index`` by this venv's pip (``--python``), and
the fresh venvs find the dependencies through a ``.pth`` line naming this venv's
site-packages (a plain path: the clone's editable tankctl is not on it).
"""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import tarfile
import zipfile
from pathlib import Path

import pytest
from mcap_check import read_validated

ROOT = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    out = tmp_path_factory.mktemp("dist")
    proc = subprocess.run(
        [sys.executable, "-m", "build", "--no-isolation", "--outdir", str(out), str(ROOT)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    (wheel,) = out.glob("*.whl")
    (sdist,) = out.glob("*.tar.gz")
    return wheel, sdist


def fresh_venv(where: Path, package: Path) -> Path:
    """A fresh venv with ``package`` (a wheel or an sdist) installed; its bin/ folder."""
    venv = where / "v"
    # Without its own pip or setuptools: this venv's pip installs into it (--python), and
    # an sdist builds with this venv's setuptools (the one pyproject.toml asks for).
    subprocess.run(
        [sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120
    )
    bindir = venv / ("Scripts" if os.name == "nt" else "bin")
    py = bindir / "python"
    site = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    # The dependencies (and, for an sdist, setuptools to build it) from this venv.
    (Path(site) / "_tankctl_test_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps",
         "--no-index", "--no-build-isolation", str(package)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return bindir


@pytest.fixture(scope="module")
def installed(built: tuple[Path, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv with the wheel installed; returns its bin/ folder."""
    return fresh_venv(tmp_path_factory.mktemp("venv"), built[0])


def user_env(home: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("TANKCTL_")}
    env.update(HOME=str(home), XDG_CONFIG_HOME=str(home / ".config"), PYTHONPATH="")
    return env


def tankctl(
    bindir: Path, cwd: Path, env: dict[str, str], *args: str
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(bindir / "tankctl"), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_the_sdist_and_the_wheel_carry_the_shipped_files(built: tuple[Path, Path]) -> None:
    wheel, sdist = built
    names = set(zipfile.ZipFile(wheel).namelist())
    for shipped in ("hardware/sim.yaml", "hardware/lab-tank.yaml", "config/run.yaml"):
        assert f"tankctl/data/{shipped}" in names
    assert "tankctl/data/config/gains/tuned-robust.yaml" in names
    assert "tankctl/py.typed" in names
    meta = (
        zipfile.ZipFile(wheel)
        .read(next(n for n in names if n.endswith(".dist-info/METADATA")))
        .decode()
    )
    assert "License-Expression: MIT" in meta
    assert "Classifier: Programming Language :: Python :: 3.11" in meta
    with tarfile.open(sdist) as tar:
        members = {m.name.split("/", 1)[1] for m in tar.getmembers() if "/" in m.name}
    assert {"hardware/sim.yaml", "config/gains/tuned.yaml", "setup.py"} <= members


def test_the_installed_wheel_runs_from_an_empty_folder(installed: Path, tmp_path: Path) -> None:
    home = tmp_path / "home"
    home.mkdir()
    work = tmp_path / "empty"
    work.mkdir()
    env = user_env(home)

    out = tankctl(
        installed, work, env,
        "run", "--controller", "ntsmc", "--setpoint", "40", "--speed", "max",
        "--duration", "60", "--no-console",
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    (log,) = (work / "runs").glob("*.mcap")
    assert f"tankctl analyze runs/{log.name}" in out.stdout  # what to run next
    topics = read_validated(log)
    assert len(topics["/tank/sample"]) == 601
    stopped = [e["message"] for e in topics["/tank/event"] if e["message"].startswith("STOPPED")]
    assert stopped == ["STOPPED: finished; output 0 V"]

    nosuch = tankctl(installed, work, env, "run", "--rig", "nosuch", "--setpoint", "40")
    assert nosuch.returncode == 2
    (line,) = nosuch.stderr.strip().splitlines()
    assert "no rig named 'nosuch'" in line
    assert "./hardware" in line and str(home / ".config" / "tankctl" / "hardware") in line
    assert "tankctl/data/hardware" in line  # the shipped defaults, inside the install
    assert "rigs there: lab-tank, sim" in line

    paths = tankctl(installed, work, env, "paths")
    assert paths.returncode == 0, paths.stderr
    assert "shipped defaults" in paths.stdout and "tankctl/data" in paths.stdout

    calibrate = tankctl(
        installed, work, env,
        "check", "--rig", "lab-tank", "--calibrate", "--empty-v", "0.02", "--known-v", "2.47",
        "--known-level", "50", "--yes",
    )  # fmt: skip
    assert calibrate.returncode == 2 and "shipped inside the installed tankctl" in calibrate.stderr

    init = tankctl(installed, work, env, "init", "lab")
    assert init.returncode == 0, init.stderr
    lab = work / "lab"
    assert (lab / "hardware" / "lab-tank.yaml").is_file()
    assert (lab / "config" / "gains" / "tuned-robust.yaml").is_file()
    assert (lab / "README.md").is_file()
    check = tankctl(installed, lab, env, "check", "--rig", "sim")
    assert check.returncode == 0, check.stdout + check.stderr
    # The lab folder is searched first: an edit there is the one a run uses.
    again = tankctl(installed, work, env, "init", "lab")
    assert again.returncode == 2 and "exists already" in again.stderr


def test_the_sdist_installs_and_runs_too(built: tuple[Path, Path], tmp_path: Path) -> None:
    bindir = fresh_venv(tmp_path, built[1])
    home = tmp_path / "home"
    home.mkdir()
    work = tmp_path / "empty"
    work.mkdir()
    out = tankctl(
        bindir, work, user_env(home),
        "run", "--setpoint", "40", "--speed", "max", "--duration", "5", "--no-console",
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    (log,) = (work / "runs").glob("*.mcap")
    assert len(read_validated(log)["/tank/sample"]) == 51
    paths = tankctl(bindir, work, user_env(home), "paths")
    assert "tankctl/data" in paths.stdout  # the installed copy, not this clone
