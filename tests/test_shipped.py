"""Shipped data: found in the checkout by one helper, and every data file listed for the wheel."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from uav_planner.bench.runner import DEFAULT_MAPS
from uav_planner.demo import DEFAULT_MISSION
from uav_planner.shipped import shipped_path

ROOT = Path(__file__).resolve().parents[1]


def test_the_checkout_data_is_found() -> None:
    assert shipped_path("missions", "default.plan") == ROOT / "missions" / "default.plan"
    assert shipped_path("models") == ROOT / "models"
    assert DEFAULT_MISSION == ROOT / "missions" / "default.plan" and DEFAULT_MISSION.is_file()
    assert DEFAULT_MAPS == ROOT / "missions" / "bench"
    assert len(list(DEFAULT_MAPS.glob("*.json"))) == 15


def test_an_unknown_folder_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown shipped folder 'docs'"):
        shipped_path("docs", "x")  # type: ignore[arg-type]


def test_pyproject_lists_every_package_and_ships_the_data() -> None:
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for p in (ROOT / "uav_planner").rglob("__init__.py")
    }
    data_dirs: dict[str, str] = tool["package-dir"]
    assert set(data_dirs) == {"uav_planner._missions", "uav_planner._models"}
    assert found | set(data_dirs) == set(tool["packages"])
    for package, folder in data_dirs.items():
        listed = {p for glob in tool["package-data"][package] for p in (ROOT / folder).glob(glob)}
        wanted = {
            p
            for p in (ROOT / folder).rglob("*")
            if p.is_file() and p.suffix != ".py" and "__pycache__" not in p.parts
        }
        assert listed == wanted, (package, sorted(map(str, wanted ^ listed)))
