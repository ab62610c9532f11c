"""``--plants``: grid names, named plants and files, and which wins."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from tankctl.batch.plantset import parse_plants
from tankctl.config import FopdtPlant, TorricelliPlant
from tankctl.core.errors import UsageError

ROOT = Path(__file__).resolve().parent.parent


def test_grid_names_give_their_plants() -> None:
    (_, fopdt), (_, tank) = parse_plants("fopdt-0.85-50-8, tank-0.64-35-4")
    assert fopdt == FopdtPlant(gain=0.85, tau_s=50.0, dead_time_s=8.0)
    assert isinstance(tank, TorricelliPlant) and tank.identified_dead_time_s == 4.0


def test_a_model_file_named_like_a_grid_plant_is_the_file(tmp_path: Path) -> None:
    # identify -o fopdt-slow.yaml is a natural name for an FOPDT rig's model file.
    path = tmp_path / "fopdt-slow.yaml"
    shutil.copy(ROOT / "config" / "models" / "eq29.yaml", path)
    [(name, plant)] = parse_plants(str(path))
    assert name == str(path) and isinstance(plant, FopdtPlant) and plant.gain == 0.64


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("fopdt-0.85-50", "expected fopdt-K-T-L"),
        ("tank-0-35-4", "K and T must be > 0"),
        ("nowhere", "unknown plant 'nowhere'"),
    ],
)
def test_bad_plants_are_one_line(text: str, message: str) -> None:
    with pytest.raises(UsageError, match=message):
        parse_plants(text)
