"""Real users' missions, whole: read, routed around zones across their legs, every item kept.

Every file ground stations load is read, every mission is planned around zones laid across its
legs (or written back unchanged), no item is lost, and no leg touches a zone.

The corpus is tests/data/real/ (SOURCES.md names each file's origin). The figures of the same
run are ``benchmarks/real_corpus.py``'s.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from uav_planner.bench.corpus import closest_approach, lost_items, zones_across
from uav_planner.errors import MissionError, MissionFileError
from uav_planner.io import read_item_file, read_mission
from uav_planner.planning.missions import TOUCH_GAP_M, route_mission
from uav_planner.planning.planners import Planner
from uav_planner.vocabulary import MissionType

REAL = Path(__file__).parent / "data" / "real"
FILES = sorted(p for p in REAL.rglob("*") if p.is_file() and p.name != "SOURCES.md")

REFUSED = {
    # QGroundControl refuses these too (its MissionController / MissionItem loaders).
    "BPLA_fire_smoke_human-in-the-forest__artifacts_mission.plan": "version: is 2",
    "BPLA_fire_smoke_human-in-the-forest__mission.plan": "version: is 2",
    "FlightEnergySimulation__test_munich_flight.plan": "does not load this item",
    "FlightEnergySimulation__vtol_mission.plan": "type: missing",
    "MAVSDK__qgroundcontrol_sample_with_survey_missing_items.plan": "QGroundControl generated",
    "MAVSDK__qgroundcontrol_sample_with_survey_wrong_version.plan": "survey version 9",
    "MAVSDK__qgroundcontrol_sample_without_mission.plan": "mission: missing",
    "MAVSDK__qgroundcontrol_sample_wrong_overall_version.plan": "version: is 42",
    "PX4__fw_mission.plan": "not valid JSON",
    "SwarmUAV-UET__plan_obj.json": "plannedHomePosition: missing",
    # QGroundControl loads these; this package cannot use them as they are.
    "MAVSDK__qgroundcontrol_sample_with_structured_scan.plan": "structure scan (StructureScan)",
    "pathplanning__ff.plan": "latitude 121 is out of range",
    # Version 1 .mission files: QGroundControl requires complexItems (these have none), and
    # generates a first-format survey's waypoints itself.
    "qgc__100Waypoints.mission": "complexItems: missing",
    "qgc__800Waypoints.mission": "complexItems: missing",
    "SUAS-Competition__demo_waypoints.mission": "complexItems: holds surveys",
    # Not mission files: a headerless comma list, a pre-WPL list. Each gets the one line naming
    # the formats read.
    "mission-uploader__fence.txt": "not a mission file",
    "qgc__waypoints_A0_circlev13_redesign.txt": "not a mission file",
}
"""Files refused, each with its one line's telling part."""

FAR = {
    # ArduPilot autotest missions whose items lie thousands of km from their home row (the test
    # moves home): written back unchanged without zones, refused (exit 2) with them.
    "ardupilot__copter_terrain_mission.txt",
    "ardupilot__ICEngineMission_mission.txt",
    "ardupilot__sub_mission.txt",
    "qgc__waypoints.txt",
}

PLANNER = Planner("shortest")


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_a_real_file_is_read_planned_and_kept(path: Path) -> None:
    try:
        mission = read_mission(path)
    except MissionFileError as e:
        alone = _fence_or_rally(path)
        if alone is not None:
            assert alone in str(e)
            return
        assert path.name in REFUSED, str(e)
        assert REFUSED[path.name] in str(e) and "\n" not in str(e)
        return
    assert path.name not in REFUSED, "read, but listed as refused"
    # As it is: its own zones, if any, else nothing to avoid and every item written back.
    plain = route_mission(mission, PLANNER) if not mission.no_fly else None
    if plain is not None and plain.nothing_to_avoid:
        assert plain.mission.entries == mission.entries
    # With zones across its longest legs.
    try:
        route = route_mission(zones_across(mission), PLANNER)
    except MissionError as e:
        assert path.name in FAR and "km from" in str(e), str(e)
        return
    assert path.name not in FAR
    assert lost_items(mission, route.mission) == []
    gap = closest_approach(route.mission)
    if math.isfinite(gap):
        near = any("within the" in w for w in route.warnings)
        assert gap > 0 if near else gap >= max(route.clearance_m, TOUCH_GAP_M) - 0.02, gap


def _fence_or_rally(path: Path) -> str | None:
    try:
        alone = read_item_file(path)
    except MissionFileError:
        return None
    if alone is None:
        return None
    return "fence" if alone[0] == MissionType.FENCE else "rally"


def test_the_corpus_is_large_and_mostly_read() -> None:
    """At least 100 real files, and at most the listed ones refused."""
    assert len(FILES) >= 100
    assert len(REFUSED) < 0.1 * len(FILES)
