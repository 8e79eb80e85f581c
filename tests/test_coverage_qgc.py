"""Surveys of the real corpus: QGC's own pattern without zones, and regenerated around a zone."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uav_planner import (
    CameraCalc,
    GeoCircle,
    Mission,
    SurveyOptions,
    regenerate_survey,
    survey,
    survey_blocked,
)
from uav_planner.geometry.frames import LocalFrame
from uav_planner.geometry.safety import check_items
from uav_planner.geometry.workspace import Workspace
from uav_planner.io import read_mission
from uav_planner.vocabulary import Command

REAL = Path(__file__).parent / "data" / "real" / "plan"

# Surveys saved by QGroundControl 4 (survey version 5): their items are QGC's own pattern.
QGC_SURVEYS = [
    "sky_mission__survey.plan",
    "Autonomous-Drone__mission.plan",
    "test_split_qgc_plan__test.plan",
    "MAVSDK__mission_qgroundcontrol_sample_with_survey.plan",
]


def _survey_doc(name: str) -> dict[str, Any]:
    doc = json.loads((REAL / name).read_text())
    return next(i for i in doc["mission"]["items"] if i.get("complexItemType") == "survey")


def _options(item: dict[str, Any]) -> SurveyOptions:
    ts = item["TransectStyleComplexItem"]
    return SurveyOptions(
        angle_deg=item["angle"],
        turnaround_m=ts["TurnAroundDistance"],
        fly_alternate=item["flyAlternateTransects"],
        trigger_in_turnaround=ts["CameraTriggerInTurnAround"],
        hover_and_capture=ts["HoverAndCapture"],
        refly_90=ts["Refly90Degrees"],
    )


@pytest.mark.parametrize("name", QGC_SURVEYS)
def test_a_survey_without_zones_is_qgcs_own_pattern(name: str) -> None:
    item = _survey_doc(name)
    ts = item["TransectStyleComplexItem"]
    area = [(p[0], p[1]) for p in item["polygon"]]
    r = survey(
        area, CameraCalc.from_qgc(ts["CameraCalc"]), [], options=_options(item), clearance_m=0
    )
    saved = ts["Items"]
    frame = LocalFrame(*area[0])
    theirs = frame.to_local(np.array([s["params"][4:6] for s in saved if s["command"] == 16]))
    ours = r.path
    assert len(ours) == len(theirs)
    gap = np.hypot(*(theirs[:, None, :] - ours[None, :, :]).transpose(2, 0, 1))
    # Every waypoint of QGC's has one of ours within 10 cm and the other way round (ours stop
    # 5 cm inside the polygon so that they are inside the free space).
    assert gap.min(axis=1).max() < 0.1
    assert gap.min(axis=0).max() < 0.1
    assert sorted(i.command for i in r.items) == sorted(s["command"] for s in saved)
    shots = ts["CameraShots"]
    assert abs(r.photo_count - shots) <= 0.02 * shots


def _with_zones(name: str) -> tuple[Mission, int]:
    mission = read_mission(REAL / name)
    group = next(i for i, c in enumerate(mission.complex_items) if c.kind == "survey")
    poly = np.array(json.loads(mission.complex_items[group].raw)["polygon"])[:, :2]
    centre = poly.mean(axis=0)
    frame = LocalFrame(*centre)
    block = frame.to_geo(np.array([[40.0, -20], [70, -20], [70, 20], [40, 20]]))
    zones = dataclasses.replace(
        mission,
        no_fly=(tuple((float(a), float(b)) for a, b in block),),
        no_fly_circles=(GeoCircle((float(centre[0]), float(centre[1])), 25.0),),
    )
    return zones, group


def test_regenerate_survey_on_a_real_plan_with_a_zone_inside() -> None:
    mission, group = _with_zones("sky_mission__survey.plan")
    ws = Workspace.from_mission(mission)
    assert survey_blocked(mission, group, ws)
    entries, r = regenerate_survey(mission, group, ws)
    members = [i for i, e in enumerate(mission.entries) if e.group == group]
    old = [mission.entries[i] for i in members]
    assert all(e.group == group for e in entries)
    qgc = json.loads(mission.complex_items[group].raw)["TransectStyleComplexItem"]
    assert r.transect_count > len(qgc["VisualTransectPoints"]) // 4  # the zones cut transects
    assert r.coverage >= 0.99
    # The survey's own altitude and frame are kept; its camera runs at its trigger distance.
    wps = [e.item for e in entries if e.item.command == Command.NAV_WAYPOINT]
    assert {(w.frame, w.z) for w in wps} == {(old[0].item.frame, old[0].item.z)}
    trig = {e.item.param1 for e in entries if e.item.command == Command.DO_SET_CAM_TRIGG_DIST}
    assert sorted(trig) == [0.0, pytest.approx(18.857593688362922)]
    # The whole mission with the new entries flies clear of both zones.
    new = mission.entries[: members[0]] + tuple(entries) + mission.entries[members[-1] + 1 :]
    pts = np.array([[e.item.lat, e.item.lon] for e in new if e.item.has_position])
    assert ws.path_violations(ws.frame.to_local(pts)) == []
    check_items(
        [e.item for e in new],
        [],
        zones=[*mission.no_fly, *mission.no_fly_circles],
        clearance_m=mission.clearance_m,
    )
    # Without the zones its transects would cross them: the file's own items do.
    before = np.array([[e.item.lat, e.item.lon] for e in old if e.item.has_position])
    assert ws.path_violations(ws.frame.to_local(before))


def test_a_survey_away_from_the_zones_is_not_blocked() -> None:
    mission = read_mission(REAL / "sky_mission__survey.plan")
    group = next(i for i, c in enumerate(mission.complex_items) if c.kind == "survey")
    far = dataclasses.replace(mission, no_fly_circles=(GeoCircle((50.92, 6.24), 20.0),))
    assert not survey_blocked(far, group, Workspace.from_mission(far))
