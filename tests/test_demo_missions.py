"""The demo missions in missions/*.plan: valid, worth planning, and reproducible by their script."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from types import ModuleType

import pytest
from shapely.geometry import Polygon

from uav_planner.cli import main
from uav_planner.errors import MissionFileError
from uav_planner.io import load_mission, read_mission, read_plan_items
from uav_planner.mission import Flavour

MISSIONS = Path(__file__).resolve().parents[1] / "missions"


def _script() -> ModuleType:
    spec = importlib.util.spec_from_file_location(
        "make_demo_missions", MISSIONS / "make_demo_missions.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up here
    spec.loader.exec_module(module)
    return module


SCRIPT = _script()
FILES = [make().file for make in SCRIPT.LAYOUTS]


def test_there_are_three_demo_missions_and_a_default() -> None:
    assert len(FILES) >= 3 and "default.plan" in FILES
    assert sorted(p.name for p in MISSIONS.glob("*.plan")) == sorted(FILES)


@pytest.mark.parametrize("name", FILES)
def test_demo_mission_is_valid_and_worth_planning(name: str) -> None:
    mission = load_mission(MISSIONS / name)
    SCRIPT.check(mission)  # connected, goal out of sight, 5–20 polygons, 0.5–3 km across
    assert mission.clearance_m == SCRIPT.CLEARANCE_M
    assert any(not Polygon(r).equals(Polygon(r).convex_hull) for r in mission.no_fly)
    # Its one item is the goal, flown straight from home through the zones: read, not sent.
    mission_items, fence, rally = read_plan_items(
        MISSIONS / name, flavour=Flavour.PX4, check_mission=False
    )
    assert len(mission_items) == 1 and fence and rally
    with pytest.raises(MissionFileError, match="leaves the free space"):
        read_plan_items(MISSIONS / name, flavour=Flavour.PX4)


@pytest.mark.parametrize("make", SCRIPT.LAYOUTS, ids=FILES)
def test_committed_file_is_what_the_script_writes(make: object) -> None:
    layout = make()  # type: ignore[operator]
    built, _ = SCRIPT.mission_of(layout)
    committed = load_mission(MISSIONS / layout.file)
    assert committed.name == built.name and committed.home == built.home
    assert math.dist(committed.goal, built.goal) < 1e-9
    for a, b in zip(committed.no_fly + committed.fence, built.no_fly + built.fence, strict=True):
        assert max(math.dist(p, q) for p, q in zip(a, b, strict=True)) < 1e-9


@pytest.mark.parametrize("name", FILES)
def test_validate_reports_the_goal_blocked(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", str(MISSIONS / name)]) == 0
    assert "(blocked)" in capsys.readouterr().out


def _plane_script() -> ModuleType:
    sys.path.insert(0, str(MISSIONS))  # it builds on make_demo_missions' farmland site
    try:
        spec = importlib.util.spec_from_file_location(
            "make_plane_mission", MISSIONS / "make_plane_mission.py"
        )
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(MISSIONS))
    return module


def test_the_plane_mission_is_a_plane_whose_legs_cross_zones(
    capsys: pytest.CaptureFixture[str],
) -> None:
    script = _plane_script()
    committed = read_mission(script.FILE)
    built = script.plane_mission()
    assert (committed.info.vehicle_type, committed.info.firmware_type) == (1, 3)
    assert committed.items == built.items and committed.clearance_m == built.clearance_m == 20.0
    for a, b in zip(committed.no_fly + committed.fence, built.no_fly + built.fence, strict=True):
        assert max(math.dist(p, q) for p, q in zip(a, b, strict=True)) < 1e-9
    assert 18 in [int(it.command) for it in committed.items]  # a LOITER_TURNS
    assert main(["validate", str(script.FILE)]) == 0
    assert "5 legs, 3 crossing a zone" in capsys.readouterr().out
