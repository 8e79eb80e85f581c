"""A survey planned anew around the zones reads back as the same survey (``uavPlanner.surveys``)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import pytest
from test_coverage_qgc import _with_zones

from uav_planner.io import read_mission
from uav_planner.io.export import write_routed
from uav_planner.mission import Mission
from uav_planner.planning.missions import route_mission
from uav_planner.planning.planners import Planner


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> tuple[Mission, int, Path]:
    """The corpus survey with zones across it, routed and written as a .plan."""
    mission, group = _with_zones("sky_mission__survey.plan")
    route = route_mission(mission, Planner("shortest"))
    assert route.regenerated == (group,)
    out = tmp_path_factory.mktemp("replanned") / "out.plan"
    _, notes = write_routed(out, route.mission)
    assert any("planned anew" in n for n in notes)
    return mission, group, out


def test_the_key_keeps_the_original_survey_and_its_items(
    written: tuple[Mission, int, Path],
) -> None:
    mission, group, out = written
    doc = json.loads(out.read_text())
    (record,) = doc["uavPlanner"]["surveys"]
    assert record["complexItem"] == json.loads(mission.complex_items[group].raw)  # verbatim
    items = doc["mission"]["items"]
    span = items[record["first"] : record["first"] + record["count"]]
    assert all(i["type"] == "SimpleItem" for i in items)  # no complex item QGC would regenerate
    assert len(span) == record["count"] > 50


def test_a_written_plan_reads_back_as_the_same_survey(written: tuple[Mission, int, Path]) -> None:
    mission, group, out = written
    back = read_mission(out)
    (survey,) = back.complex_items
    assert survey.kind == "survey" and survey.replanned
    assert json.loads(survey.raw) == json.loads(mission.complex_items[group].raw)
    record = json.loads(out.read_text())["uavPlanner"]["surveys"][0]
    members = [k for k, e in enumerate(back.entries) if e.group == 0]
    assert members == list(range(record["first"], record["first"] + record["count"]))
    assert back.info.notes == ()


def test_a_read_back_survey_is_replanned_from_its_own_parameters_with_new_zones(
    written: tuple[Mission, int, Path], tmp_path: Path
) -> None:
    mission, _, out = written
    back = read_mission(out)
    # The written file keeps the input's geofence; put the zones back in, and one more.
    zoned = dataclasses.replace(back, no_fly=mission.no_fly, no_fly_circles=mission.no_fly_circles)
    route = route_mission(zoned, Planner("shortest"))
    assert route.regenerated == (0,)
    assert any("meets a zone: planned anew" in w for w in route.warnings)
    again = tmp_path / "again.plan"
    write_routed(again, route.mission)
    doc = json.loads(again.read_text())
    (record,) = doc["uavPlanner"]["surveys"]
    assert record["complexItem"] == json.loads(mission.complex_items[0].raw)
    # Written again from the same parameters and zones: the same pattern.
    first = json.loads(out.read_text())["uavPlanner"]["surveys"][0]
    assert (record["first"], record["count"], record["check"]) == (
        first["first"],
        first["count"],
        first["check"],
    )


def _edit(out: Path, tmp_path: Path, change: Any) -> Path:
    doc = json.loads(out.read_text())
    change(doc)
    edited = tmp_path / "edited.plan"
    edited.write_text(json.dumps(doc))
    return edited


def _move_one(doc: dict[str, Any]) -> None:
    record = doc["uavPlanner"]["surveys"][0]
    span = doc["mission"]["items"][record["first"] : record["first"] + record["count"]]
    waypoint = [i for i in span if i["command"] == 16][3]
    waypoint["params"][4] += 1e-5  # a waypoint dragged in QGC, 1 m


def _drop_one(doc: dict[str, Any]) -> None:
    record = doc["uavPlanner"]["surveys"][0]
    del doc["mission"]["items"][record["first"] + 3]


@pytest.mark.parametrize("change", [_move_one, _drop_one], ids=["moved", "removed"])
def test_edited_items_are_plain_items_and_a_note_says_so(
    written: tuple[Mission, int, Path], tmp_path: Path, change: Any
) -> None:
    _, _, out = written
    back = read_mission(_edit(out, tmp_path, change))
    assert back.complex_items == ()
    assert all(e.group is None for e in back.entries)
    (note,) = back.info.notes
    assert "no longer the" in note and "read as plain items" in note
    assert "\n" not in note


def test_a_malformed_record_is_ignored_with_a_note(
    written: tuple[Mission, int, Path], tmp_path: Path
) -> None:
    _, _, out = written

    def bad(doc: dict[str, Any]) -> None:
        doc["uavPlanner"]["surveys"][0]["count"] = 10**6

    back = read_mission(_edit(out, tmp_path, bad))
    assert back.complex_items == ()
    assert back.info.notes == ("uavPlanner.surveys[0] names no run of simple items: ignored",)


def test_a_plan_without_replanned_surveys_has_no_surveys_key(tmp_path: Path) -> None:
    # A survey that meets no zone is written back as QGC's own complex item, with no record.
    mission, group = _with_zones("sky_mission__survey.plan")
    free = dataclasses.replace(mission, no_fly=(), no_fly_circles=())
    route = route_mission(free, Planner("shortest"))
    out = tmp_path / "free.plan"
    write_routed(out, route.mission)
    doc = json.loads(out.read_text())
    assert "surveys" not in doc.get("uavPlanner", {})
    assert read_mission(out).complex_items[0].raw == mission.complex_items[group].raw
