"""Real users' missions, whole: read, routed around zones across their legs, every item kept.

Every file ground stations load is read, every mission is planned around zones laid across its
legs (or written back unchanged), no item is lost, and no leg touches a zone. The corpus is
tests/data/real/ (SOURCES.md names each file's origin); ``benchmarks/real_corpus.py`` gives the
figures of the same run (:func:`uav_planner.bench.corpus.evaluate`).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from uav_planner.bench.corpus import evaluate
from uav_planner.planning.missions import TOUCH_GAP_M
from uav_planner.planning.planners import Planner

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
    # Version 1 .mission files: QGroundControl requires complexItems (these have none), and
    # generates a first-format survey's waypoints itself.
    "qgc__100Waypoints.mission": "complexItems: missing",
    "qgc__800Waypoints.mission": "complexItems: missing",
    "SUAS-Competition__demo_waypoints.mission": "complexItems: holds surveys",
    # QGroundControl loads these; this package cannot use them as they are.
    "MAVSDK__qgroundcontrol_sample_with_structured_scan.plan": "structure scan (StructureScan)",
    "pathplanning__ff.plan": "latitude 121 is out of range",
    # Not mission files: a headerless comma list, a pre-WPL list. Each gets the one line naming
    # the formats read.
    "mission-uploader__fence.txt": "not a mission file",
    "qgc__waypoints_A0_circlev13_redesign.txt": "not a mission file",
}
"""Files refused, each with its one line's telling part."""

FAR = {
    # Test missions whose items lie thousands of km from their home row (ArduPilot's autotests
    # move home): written back unchanged without zones, refused (exit 2) with them.
    "ardupilot__copter_terrain_mission.txt",
    "ardupilot__ICEngineMission_mission.txt",
    "ardupilot__sub_mission.txt",
    "qgc__waypoints.txt",
}

PLANNER = Planner("shortest")


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_a_real_file_is_read_planned_and_kept(path: Path) -> None:
    out = evaluate(path, PLANNER)
    if out.status == "refused":
        assert path.name in REFUSED, out.message
        assert REFUSED[path.name] in out.message and "\n" not in out.message
        return
    assert path.name not in REFUSED, f"{out.status}, but listed as refused"
    assert out.status in ("fence", "rally", "planned", "far"), out.message
    if out.status == "far":
        assert path.name in FAR and "km from" in out.message, out.message
        return
    assert path.name not in FAR
    if out.status == "planned":
        assert out.lost == ()
        floor = TOUCH_GAP_M if out.near else max(out.clearance_m, TOUCH_GAP_M) - 0.02
        assert out.gap_m > 0 and out.gap_m >= floor, out.gap_m


def test_the_corpus_is_large_and_mostly_read() -> None:
    """At least 100 real files, and at most the listed ones refused."""
    assert len(FILES) >= 100
    assert len(REFUSED) < 0.1 * len(FILES)
