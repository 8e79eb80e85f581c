"""The real ``.plan`` corpus: every file QGroundControl loads is read, every item kept in order.

The files are under tests/data/real/plan (tests/data/real/SOURCES.md gives their origin). A file
QGroundControl's loader refuses (its ``PlanMasterController``/``MissionController``/
``MissionItem::load``) is refused here too, with one line; so is one whose home is not on Earth
or whose waypoints have no altitude.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from uav_planner.errors import MissionFileError
from uav_planner.io import checks
from uav_planner.io.qgc_items import same_item
from uav_planner.io.qgc_plan import parse_plan, read_plan_items, write_plan_mission
from uav_planner.mission import Flavour, Mission
from uav_planner.vocabulary import Command

CORPUS = Path(__file__).parent / "data" / "real" / "plan"
FILES = sorted(p for p in CORPUS.iterdir() if p.suffix in (".plan", ".json"))

REFUSED = {
    # QGroundControl refuses these too:
    "BPLA_fire_smoke_human-in-the-forest__artifacts_mission.plan": "version: is 2",
    "BPLA_fire_smoke_human-in-the-forest__mission.plan": "version: is 2",
    "FlightEnergySimulation__test_munich_flight.plan": "holds 7 values beside a coordinate",
    "FlightEnergySimulation__vtol_mission.plan": "mission.items[0].type: missing",
    "MAVSDK__qgroundcontrol_sample_with_structured_scan.plan": "a structure scan (StructureScan)",
    "MAVSDK__qgroundcontrol_sample_with_survey_missing_items.plan": "Items: missing or empty",
    "MAVSDK__qgroundcontrol_sample_with_survey_wrong_version.plan": "survey version 9",
    "MAVSDK__qgroundcontrol_sample_without_mission.plan": "mission: missing",
    "MAVSDK__qgroundcontrol_sample_wrong_overall_version.plan": "version: is 42",
    "PX4__fw_mission.plan": "not valid JSON",
    "SwarmUAV-UET__plan_obj.json": "plannedHomePosition: missing",
    # QGroundControl loads this, but there is nothing to fly: a home latitude of 121 (its
    # latitude and longitude swapped).
    "pathplanning__ff.plan": "latitude 121 is out of range",
}


def _file_items(doc: dict) -> list[dict]:
    """Every simple item of a plan in order, those of complex items in their place."""
    out: list[dict] = []
    for item in doc["mission"]["items"]:
        if item.get("type") == "ComplexItem":
            out += item["TransectStyleComplexItem"]["Items"]
        else:
            out.append(item)
    return out


def _read(path: Path) -> Mission:
    return parse_plan(path, checks.read_json(path))


def test_the_corpus_is_there() -> None:
    assert len(FILES) >= 80
    assert set(REFUSED) <= {p.name for p in FILES}


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_every_plan_qgc_loads_is_read_with_every_item(path: Path) -> None:
    if path.name in REFUSED:
        with pytest.raises(MissionFileError) as info:
            _read(path)
        message = str(info.value)
        assert REFUSED[path.name] in message and "\n" not in message
        return
    mission = _read(path)
    doc = json.loads(path.read_text(encoding="utf-8"))
    items = _file_items(doc)
    assert len(mission.entries) == len(items)
    for entry, raw in zip(mission.entries, items, strict=True):
        assert json.loads(entry.raw or "null") == raw
        assert entry.item.command == raw["command"]
        assert entry.item.autocontinue == raw["autoContinue"]
    assert mission.info.format == "plan"
    assert mission.info.firmware_type == doc["mission"].get("firmwareType")
    assert mission.clearance_source == "default"


@pytest.mark.parametrize("path", [p for p in FILES if p.name not in REFUSED], ids=lambda p: p.name)
def test_round_trip_keeps_items_frames_params_and_jumps(path: Path, tmp_path: Path) -> None:
    mission = _read(path)
    out = tmp_path / "out.plan"
    assert write_plan_mission(out, mission) == []
    back = _read(out)
    assert len(back.entries) == len(mission.entries)
    for a, b in zip(mission.entries, back.entries, strict=True):
        assert same_item(a.item, b.item), (a.label, a.item, b.item)
        assert (a.label, a.group, a.altitude_mode, a.altitude) == (
            b.label,
            b.group,
            b.altitude_mode,
            b.altitude,
        )
    assert [c.raw for c in back.complex_items] == [c.raw for c in mission.complex_items]
    before = json.loads(mission.info.doc or "{}")
    after = json.loads(out.read_text(encoding="utf-8"))
    for key in set(before) - {"mission"}:
        assert after[key] == before[key]  # groundStation, geoFence, rallyPoints, others


def test_an_untouched_survey_is_written_back_as_its_complex_item(tmp_path: Path) -> None:
    path = CORPUS / "MAVSDK__mission_qgroundcontrol_sample_with_survey.plan"
    mission = _read(path)
    assert [c.kind for c in mission.complex_items] == ["survey", "CorridorScan"]
    out = tmp_path / "out.plan"
    write_plan_mission(out, mission)
    written = json.loads(out.read_text(encoding="utf-8"))["mission"]["items"]
    source = json.loads(path.read_text(encoding="utf-8"))["mission"]["items"]
    assert [i["type"] for i in written] == [i["type"] for i in source]
    complex_written = [i for i in written if i["type"] == "ComplexItem"]
    assert complex_written == [i for i in source if i["type"] == "ComplexItem"]


def test_a_do_jump_lands_on_the_same_item_after_the_round_trip(tmp_path: Path) -> None:
    path = CORPUS / "qgc__SectionTest.plan"
    mission = _read(path)
    # The corpus has no DO_JUMP in a file QGC loads: add one to the first item, at the end.
    jump = json.dumps(
        {
            "type": "SimpleItem",
            "command": 177,
            "frame": 2,
            "params": [1, 3, 0, 0, 0, 0, 0],
            "autoContinue": True,
            "doJumpId": 99,
        }
    )
    doc = json.loads(mission.info.doc or "{}")
    doc["mission"]["items"].append(json.loads(jump))
    src = tmp_path / "jump.plan"
    src.write_text(json.dumps(doc))
    mission = _read(src)
    target = mission.entries[0]
    assert mission.entries[-1].item.param1 == 0.0
    out = tmp_path / "out.plan"
    write_plan_mission(out, mission)
    back = _read(out)
    assert back.entries[-1].item.param1 == 0.0
    assert same_item(back.entries[0].item, target.item)
    items, _, _ = read_plan_items(out, flavour=Flavour.ARDUPILOT)
    assert items[-1].command == Command.DO_JUMP and items[-1].param1 == 1.0  # home is seq 0
    items, _, _ = read_plan_items(out, flavour=Flavour.PX4)
    assert items[-1].param1 == 0.0


def test_the_upload_reader_sends_every_item_of_a_survey() -> None:
    path = CORPUS / "MAVSDK__qgroundcontrol_sample_with_survey.plan"
    mission = _read(path)
    items, _, _ = read_plan_items(path, flavour=Flavour.PX4)
    assert len(items) == len(mission.entries)
    assert all(same_item(a, e.item) for a, e in zip(items, mission.entries, strict=True))


def test_calculated_above_terrain_items_keep_their_height_and_mode() -> None:
    mission = _read(CORPUS / "qgc__PX4SITL-PX4-MultiRotor.plan")
    calc = [e for e in mission.entries if e.altitude_mode == 3]
    assert len(calc) == 2
    assert all(math.isnan(e.item.z) and e.altitude is not None for e in calc)
    with pytest.raises(MissionFileError, match="calculates it above terrain"):
        read_plan_items(CORPUS / "qgc__PX4SITL-PX4-MultiRotor.plan")
