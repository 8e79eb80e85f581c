"""The ``.plan`` item reader and writer on small plans: each item form QGC loads, and writing."""

from __future__ import annotations

import copy
import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from uav_planner.errors import MissionFileError
from uav_planner.io.qgc_items import same_item
from uav_planner.io.qgc_plan import parse_plan, write_plan_mission
from uav_planner.mission import Entry, Flavour, Mission, MissionInfo, MissionItem, deg_e7
from uav_planner.vocabulary import Frame

LAT, LON = 47.3977, 8.5456


def _wp(n: int, **extra: Any) -> dict[str, Any]:
    item = {
        "type": "SimpleItem",
        "command": 16,
        "frame": 3,
        "params": [0, 0, 0, None, LAT + n * 1e-4, LON, 20 + n],
        "autoContinue": True,
        "doJumpId": n + 1,
    }
    return item | extra


def _plan(items: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "version": 2,
            "firmwareType": 12,
            "vehicleType": 20,
            "cruiseSpeed": 16,
            "hoverSpeed": 4,
            "plannedHomePosition": [LAT, LON, 400],
            "items": items,
        },
        "geoFence": {"version": 2, "polygons": [], "circles": []},
        "rallyPoints": {"version": 2, "points": []},
        "somethingElse": {"kept": True},
    }


def _survey(items: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "type": "ComplexItem",
        "complexItemType": "survey",
        "version": 5,
        "TransectStyleComplexItem": {"version": 1, "Items": items, "CameraCalc": {}},
        "polygon": [[LAT, LON], [LAT, LON + 1e-3], [LAT + 1e-3, LON]],
    }


def _parse(doc: dict[str, Any], name: str = "x.plan") -> Mission:
    return parse_plan(Path(name), json.loads(json.dumps(doc)))


def _error(doc: dict[str, Any]) -> str:
    with pytest.raises(MissionFileError) as info:
        _parse(doc)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_the_older_item_forms_read_as_the_current_one() -> None:
    current = _wp(0, params=[1, 2, 3, 4, LAT, LON, 25])
    v2 = {k: v for k, v in current.items() if k != "params"} | {
        "params": [1, 2, 3, 4],
        "coordinate": [LAT, LON, 25],
    }
    v1 = {k: v for k, v in v2.items() if k != "params"} | {
        "type": "missionItem",
        "param1": 1,
        "param2": 2,
        "param3": 3,
        "param4": 4,
    }
    items = [_parse(_plan([form])).entries[0].item for form in (current, v2, v1)]
    assert all(same_item(items[0], it) for it in items[1:])
    assert items[0] == MissionItem(
        16, Frame.GLOBAL_RELATIVE_ALT_INT, deg_e7(LAT), deg_e7(LON), 25.0, 1.0, 2.0, 3.0, 4.0
    )


def test_a_null_param_of_the_first_form_is_zero_as_qgc_reads_it() -> None:
    v1 = {"type": "missionItem", "command": 16, "frame": 3, "autoContinue": True}
    v1 |= {"param1": None, "param2": 0, "param3": 0, "param4": 0, "coordinate": [LAT, LON, 9]}
    assert _parse(_plan([v1])).entries[0].item.param1 == 0.0


def test_calculated_above_terrain_with_a_null_altitude_is_kept() -> None:
    calc = _wp(0, frame=0, AltitudeMode=3, Altitude=35, AMSLAltAboveTerrain=None)
    calc["params"][6] = None
    given = copy.deepcopy(calc) | {"AMSLAltAboveTerrain": 512.5}
    a, b = (_parse(_plan([c])).entries[0] for c in (calc, given))
    assert math.isnan(a.item.z) and (a.altitude_mode, a.altitude) == (3, 35.0)
    assert a.item.frame == Frame.GLOBAL_INT and a.item.has_position
    assert b.item.z == 512.5  # the AMSL altitude QGC computed
    # Another mode with a null altitude has no height at all: kept, to be routed on its
    # position; it is refused only where it would be uploaded (items.wire_items).
    c = _parse(_plan([calc | {"AltitudeMode": 1}])).entries[0]
    assert math.isnan(c.item.z) and c.altitude_mode == 1


@pytest.mark.parametrize(
    ("item", "expected"),
    [
        (
            {"Type": "SimpleItem", "Command": 16, "Params": [0] * 7},
            "mission.items[0]: has capitalised keys",
        ),
        ({"command": 16, "frame": 3, "params": [0] * 7}, "mission.items[0].type: missing"),
        (_wp(0) | {"coordinate": [LAT, LON, 5]}, "holds 7 values beside a coordinate"),
        ({k: v for k, v in _wp(0).items() if k != "autoContinue"}, "autoContinue: missing"),
        (_wp(0) | {"type": "Waypoint"}, "expected SimpleItem, got Waypoint"),
        (
            {"type": "ComplexItem", "complexItemType": "fwLandingPattern", "version": 2},
            "a fixed-wing landing pattern (fwLandingPattern): QGroundControl generates its items",
        ),
        (
            {"type": "ComplexItem", "complexItemType": "survey", "version": 3},
            "a survey of version 3 holds no items",
        ),
        (
            {"type": "ComplexItem", "complexItemType": "spiral"},
            "unknown complex item spiral",
        ),
        (
            {
                "type": "SimpleItem",
                "command": 177,
                "frame": 2,
                "autoContinue": True,
                "params": [7, 1, 0, 0, 0, 0, 0],
            },
            "the DO_JUMP's target doJumpId 7 is no item of the mission",
        ),
    ],
)
def test_what_qgc_would_not_load_is_one_line(item: dict[str, Any], expected: str) -> None:
    assert expected in _error(_plan([item]))


def test_survey_items_are_entries_of_their_group_in_order() -> None:
    sub = [_wp(k, doJumpId=0) for k in range(3)]
    mission = _parse(_plan([_wp(0), _survey(sub), _wp(5)]))
    assert [e.label for e in mission.entries] == [
        "mission.items[0]",
        "mission.items[1] (survey) item 0",
        "mission.items[1] (survey) item 1",
        "mission.items[1] (survey) item 2",
        "mission.items[2]",
    ]
    assert [e.group for e in mission.entries] == [None, 0, 0, 0, None]
    assert mission.complex_items[0].kind == "survey"
    assert mission.goal == pytest.approx((LAT + 5e-4, LON))
    info = mission.info
    assert (info.firmware_type, info.vehicle_type) == (12, 20)
    assert (info.cruise_speed_m_s, info.hover_speed_m_s) == (16.0, 4.0)


def test_a_mission_without_positions_has_its_goal_at_home() -> None:
    mission = _parse(_plan([]))
    assert mission.entries == () and mission.goal == mission.home


def test_a_survey_with_a_waypoint_inserted_is_written_as_simple_items(tmp_path: Path) -> None:
    sub = [_wp(k, doJumpId=0) for k in range(3)]
    mission = _parse(_plan([_wp(0), _survey(sub)]))
    new = Entry(
        MissionItem(16, Frame.GLOBAL_RELATIVE_ALT_INT, deg_e7(LAT), deg_e7(LON + 1e-4), 21.5),
        altitude_mode=1,
        altitude=21.5,
    )
    entries = (*mission.entries[:2], new, *mission.entries[2:])
    out = tmp_path / "out.plan"
    notes = write_plan_mission(out, replace(mission, entries=entries))
    assert notes == [
        "mission.items[1] (survey) was written as its 3 simple items, as waypoints were "
        "inserted among its items"
    ]
    doc = json.loads(out.read_text())
    assert [i["type"] for i in doc["mission"]["items"]] == ["SimpleItem"] * 5
    assert [i["doJumpId"] for i in doc["mission"]["items"]] == [1, 2, 3, 4, 5]
    assert doc["mission"]["items"][2]["AltitudeMode"] == 1
    assert doc["somethingElse"] == {"kept": True} and doc["groundStation"] == "QGroundControl"
    back = _parse(doc)
    assert all(same_item(a.item, b.item) for a, b in zip(entries, back.entries, strict=True))


def test_a_new_calculated_above_terrain_entry_is_written_as_qgc_saves_one(tmp_path: Path) -> None:
    mission = _parse(_plan([_wp(0)]))
    item = MissionItem(16, Frame.GLOBAL_INT, deg_e7(LAT + 1e-4), deg_e7(LON), math.nan)
    entries = (*mission.entries, Entry(item, altitude_mode=3, altitude=40.0))
    out = tmp_path / "out.plan"
    write_plan_mission(out, replace(mission, entries=entries), flavour=Flavour.ARDUPILOT)
    doc = json.loads(out.read_text())
    written = doc["mission"]["items"][1]
    assert written["params"][6] is None and written["frame"] == 0
    assert (written["AltitudeMode"], written["Altitude"]) == (3, 40.0)
    assert doc["mission"]["firmwareType"] == 3  # the flavour given
    assert _parse(doc).entries[1].altitude == 40.0


def test_a_mission_from_another_format_is_written_as_a_new_plan(tmp_path: Path) -> None:
    item = MissionItem(16, Frame.GLOBAL_RELATIVE_ALT_INT, deg_e7(LAT + 1e-4), deg_e7(LON), 30.0)
    mission = Mission(
        "m",
        (LAT, LON),
        (LAT + 1e-4, LON),
        entries=(Entry(item, "line 1"),),
        info=MissionInfo(format="wpl", firmware_type=3, vehicle_type=1),
    )
    out = tmp_path / "out.plan"
    assert write_plan_mission(out, mission) == []
    doc = json.loads(out.read_text())
    assert (doc["mission"]["firmwareType"], doc["mission"]["vehicleType"]) == (3, 1)
    assert same_item(_parse(doc).entries[0].item, item)


def test_a_nan_parameter_is_written_back_as_null(tmp_path: Path) -> None:
    src = tmp_path / "nan.plan"
    src.write_text(json.dumps(_plan([_wp(0, params=[0, 0, float("nan"), 0, LAT, LON, 20])])))
    mission = parse_plan(src, json.loads(src.read_text()))
    out = tmp_path / "out.plan"
    write_plan_mission(out, mission)
    doc = json.loads(out.read_text())  # strict JSON: no NaN token
    assert doc["mission"]["items"][0]["params"][2] is None
    assert same_item(_parse(doc).entries[0].item, mission.entries[0].item)


def test_whole_numbers_written_as_floats_are_read_as_qgc_reads_them() -> None:
    doc = _plan([_wp(0, AltitudeMode=1.0, Altitude=20, AMSLAltAboveTerrain=None)])
    doc["mission"]["firmwareType"] = 12.0
    mission = _parse(doc)
    assert (mission.info.firmware_type, mission.entries[0].altitude_mode) == (12, 1)
