"""Corridor scans: QGC's own pattern without zones, and planned anew around a zone across them.

The two real QGC corridor scans are in ``tests/data/real/plan`` (sources in
``tests/data/real/SOURCES.md``): ``flypaw__aerpaw_corridor.plan`` (FlyNet-NSF/flypaw) and the
CorridorScan of ``MAVSDK__mission_qgroundcontrol_sample_with_survey.plan`` (mavlink/MAVSDK);
their ``TransectStyleComplexItem.Items`` are the items QGroundControl generated.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon

from uav_planner import (
    CameraCalc,
    GeoCircle,
    Mission,
    MissionError,
    regenerate_survey,
    survey_blocked,
)
from uav_planner.bench.corpus import closest_approach, lost_items
from uav_planner.geometry.frames import LocalFrame
from uav_planner.geometry.safety import check_items, check_mission
from uav_planner.geometry.workspace import Workspace
from uav_planner.io import read_mission
from uav_planner.planning.corridor import (
    CorridorOptions,
    corridor,
    corridor_offsets,
    offset_polyline,
    plan_corridor,
)
from uav_planner.planning.missions import route_mission
from uav_planner.planning.planners import Planner
from uav_planner.vocabulary import Command

REAL = Path(__file__).parent / "data" / "real" / "plan"
FLYPAW = "flypaw__aerpaw_corridor.plan"
MAVSDK = "MAVSDK__mission_qgroundcontrol_sample_with_survey.plan"


def _corridor_doc(name: str) -> dict[str, Any]:
    doc = json.loads((REAL / name).read_text())
    return next(i for i in doc["mission"]["items"] if i.get("complexItemType") == "CorridorScan")


def _options(item: dict[str, Any], **more: Any) -> CorridorOptions:
    ts = item["TransectStyleComplexItem"]
    return CorridorOptions(
        width_m=item["CorridorWidth"],
        entry_point=item["EntryPoint"],
        turnaround_m=ts["TurnAroundDistance"],
        trigger_in_turnaround=ts["CameraTriggerInTurnAround"],
        hover_and_capture=ts["HoverAndCapture"],
        **more,
    )


def test_offset_polyline_and_offsets_are_qgcs() -> None:
    # An L east then north: offset 2 m to the left, its bend is where the moved edges cross.
    xy = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    np.testing.assert_allclose(offset_polyline(xy, 2.0), [[0, 2], [8, 2], [8, 10]])
    np.testing.assert_allclose(offset_polyline(xy, -2.0), [[0, -2], [12, -2], [12, 10]])
    # ceil(width / spacing) transects from width/2 − spacing/2; one on the line when narrower.
    np.testing.assert_allclose(corridor_offsets(50.0, 25.0), [12.5, -12.5])
    np.testing.assert_allclose(corridor_offsets(50.0, 20.0), [15.0, -5.0, -25.0])
    np.testing.assert_allclose(corridor_offsets(10.0, 30.0), [0.0])
    np.testing.assert_allclose(corridor_offsets(50.0, 0.1), [0.0])  # QGC's 0.5 m floor


@pytest.mark.parametrize("name", [FLYPAW, MAVSDK])
def test_a_corridor_without_zones_is_qgcs_own_pattern(name: str) -> None:
    item = _corridor_doc(name)
    ts = item["TransectStyleComplexItem"]
    line = np.array(item["polyline"])
    frame = LocalFrame(*line[0])
    camera = CameraCalc.from_qgc(ts["CameraCalc"])
    r = corridor([(a, b) for a, b in line], camera, _options(item), clearance_m=0.0)
    saved = ts["Items"]
    theirs = frame.to_local(np.array([s["params"][4:6] for s in saved if s["command"] == 16]))
    # Every waypoint in QGC's order, within 5 cm (QGC's sphere against WGS84 ENU).
    assert r.path.shape == theirs.shape
    assert np.hypot(*(r.path - theirs).T).max() < 0.05
    ours = [i.command for i in r.items]
    if name == MAVSDK:
        assert ours == [s["command"] for s in saved]
    else:
        # Saved by an older QGC, which did not swap a reversed transect's entry and exit: its
        # second transect's trigger comes at that transect's far end. The same commands.
        assert sorted(ours) == sorted(s["command"] for s in saved)
    trig = [i.param1 for i in r.items if i.command == Command.DO_SET_CAM_TRIGG_DIST]
    assert trig == [s["params"][0] for s in saved if s["command"] == 206]
    assert r.photo_count == ts["CameraShots"]
    assert r.cell_count == 1


@pytest.mark.parametrize("entry", [1, 2, 3])
def test_the_entry_point_flips_side_and_end(entry: int) -> None:
    item = _corridor_doc(MAVSDK)
    line = np.array(item["polyline"])
    frame = LocalFrame(*line[0])
    xy = frame.to_local(line)
    ws = Workspace.from_local(Polygon(xy).buffer(500.0), [], clearance_m=0.0, frame=frame)
    camera = CameraCalc.from_qgc(item["TransectStyleComplexItem"]["CameraCalc"])
    base = plan_corridor(ws, xy, camera, _options(item)).path
    path = plan_corridor(ws, xy, camera, dataclasses.replace(_options(item), entry_point=entry))
    # Two transects of 7 points, the first out and the second back: entry 1 starts on the other
    # side (the whole pattern backwards), 2 at the other end, 3 on the other side there.
    half = len(base) // 2
    first, second = base[:half], base[half:]
    want = {1: base[::-1], 2: np.concatenate([first[::-1], second[::-1]])}
    want[3] = np.concatenate([second, first])
    np.testing.assert_allclose(path.path, want[entry], atol=1e-6)


def _zoned(mission: Mission, **zones: Any) -> tuple[Mission, int, LocalFrame]:
    group = next(i for i, c in enumerate(mission.complex_items) if c.kind == "CorridorScan")
    line = np.array(json.loads(mission.complex_items[group].raw)["polyline"])
    return dataclasses.replace(mission, **zones), group, LocalFrame(*line[0])


def _mast_local() -> Polygon:
    """The mast in metres of the polyline's first vertex."""
    return Point(-32.0, -31.7).buffer(12.0)


def _mast(frame: LocalFrame) -> GeoCircle:
    """A 12 m mast on the corridor's second edge, across both transects with the clearance."""
    lat, lon = frame.to_geo(np.array([[-32.0, -31.7]]))[0]
    return GeoCircle((float(lat), float(lon)), 12.0)


def _strip(frame: LocalFrame) -> tuple[tuple[float, float], ...]:
    """A no-fly strip 8 m wide across the whole corridor."""
    box = np.array([[-30.0, -80.0], [-22.0, -80.0], [-22.0, 20.0], [-30.0, 20.0]])
    return tuple((float(a), float(b)) for a, b in frame.to_geo(box))


@pytest.mark.parametrize("zone", ["mast", "strip"])
def test_a_corridor_with_a_zone_across_it_is_planned_anew(zone: str) -> None:
    mission = read_mission(REAL / FLYPAW)
    _, group, frame = _zoned(mission)
    kw: dict[str, Any] = (
        {"no_fly_circles": (_mast(frame),)} if zone == "mast" else {"no_fly": (_strip(frame),)}
    )
    zoned, group, _ = _zoned(mission, **kw)
    ws = Workspace.from_mission(zoned)
    assert survey_blocked(zoned, group, ws)
    old = [e for e in zoned.entries if e.group == group]
    # QGC's own items fly through the zone.
    before = np.array([[e.item.lat, e.item.lon] for e in old if e.item.has_position])
    assert ws.path_violations(ws.frame.to_local(before))
    entries, r = regenerate_survey(zoned, group, ws)
    assert r.cell_count == 2  # the zone cuts the corridor in two
    assert r.coverage >= 0.99
    assert all(e.group == group and "corridor scan around zones" in e.label for e in entries)
    wps = [e.item for e in entries if e.item.command == Command.NAV_WAYPOINT]
    assert {(w.frame, w.z) for w in wps} == {(old[0].item.frame, old[0].item.z)}
    trig = {e.item.param1 for e in entries if e.item.command == Command.DO_SET_CAM_TRIGG_DIST}
    assert trig == {0.0, 25.0}
    check_items(
        [e.item for e in entries],
        [],
        zones=[*zoned.no_fly, *zoned.no_fly_circles],
        clearance_m=zoned.clearance_m,
    )
    # The whole mission, routed: the corridor replaced, every other item kept, no leg near.
    route = route_mission(zoned, Planner("shortest"))
    assert route.regenerated == (group,)
    assert lost_items(zoned, route.mission, route.regenerated) == []
    assert closest_approach(route.mission) >= zoned.clearance_m - 0.02
    check_mission(route.mission, upload=False)
    assert any("(CorridorScan) meets a zone: planned anew" in w for w in route.warnings)


def test_without_photos_at_bends_the_corridor_keeps_qgcs_gaps() -> None:
    """QGC's pattern with a footprint no wider than the spacing leaves each bend's outside open."""
    item = _corridor_doc(FLYPAW)
    ts = item["TransectStyleComplexItem"]
    line = np.array(item["polyline"])
    frame = LocalFrame(*line[0])
    xy = frame.to_local(line)
    ws = Workspace.from_local(Polygon(xy).buffer(500.0), [], clearance_m=0.0, frame=frame)
    camera = CameraCalc.from_qgc(ts["CameraCalc"])
    qgc = plan_corridor(ws, xy, camera, _options(item))
    bends = plan_corridor(ws, xy, camera, _options(item, photo_at_bends=True))
    assert qgc.coverage < 0.95 < 0.99 <= bends.coverage
    np.testing.assert_allclose(qgc.path, bends.path)


def test_hover_and_capture_around_a_zone_photographs_the_corridor() -> None:
    mission = read_mission(REAL / FLYPAW)
    _, group, frame = _zoned(mission)
    zoned, group, _ = _zoned(mission, no_fly_circles=(_mast(frame),))
    ci = zoned.complex_items[group]
    doc = json.loads(ci.raw)
    doc["TransectStyleComplexItem"]["HoverAndCapture"] = True
    doc["TransectStyleComplexItem"]["CameraTriggerInTurnAround"] = False
    zoned = dataclasses.replace(
        zoned, complex_items=(dataclasses.replace(ci, raw=json.dumps(doc)),)
    )
    entries, r = regenerate_survey(zoned, group, Workspace.from_mission(zoned))
    commands = [e.item.command for e in entries]
    assert Command.DO_SET_CAM_TRIGG_DIST not in commands
    assert commands.count(Command.IMAGE_START_CAPTURE) == len(r.photos) > 15
    assert r.coverage >= 0.99


def test_a_corridor_away_from_the_zones_is_kept() -> None:
    mission = read_mission(REAL / FLYPAW)
    far = GeoCircle((35.7300, -78.6900), 10.0)
    zoned, group, _ = _zoned(mission, no_fly_circles=(far,))
    assert not survey_blocked(zoned, group, Workspace.from_mission(zoned))
    route = route_mission(zoned, Planner("shortest"))
    assert route.regenerated == ()
    assert [e.item for e in route.mission.entries] == [e.item for e in zoned.entries]


def test_plan_replans_a_corridor_scan_across_a_zone(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``uav-planner plan`` on the real corridor with a GeoJSON strip across it."""
    from uav_planner.cli import main
    from uav_planner.io import add_no_fly

    mission = read_mission(REAL / FLYPAW)
    _, _, frame = _zoned(mission)
    ring = [[lon, lat] for lat, lon in _strip(frame)]
    geo = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {"role": "no-fly"},
                "geometry": {"type": "Polygon", "coordinates": [[*ring, ring[0]]]},
            }
        ],
    }
    zones = tmp_path / "strip.geojson"
    zones.write_text(json.dumps(geo))
    out = tmp_path / "routed.plan"
    argv = ["plan", str(REAL / FLYPAW), "--no-fly", str(zones), "--out", str(out), "--json"]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["surveys_replanned"] == ["mission.items[1]"]
    after = add_no_fly(read_mission(out), zones)
    assert closest_approach(after) >= mission.clearance_m - 0.02
    # Written as simple items: no corridor scan for QGC to regenerate through the strip. The
    # package's own key keeps the scan, so the file reads back as it, flagged replanned.
    items = json.loads(out.read_text())["mission"]["items"]
    assert all(i["type"] == "SimpleItem" for i in items)
    (scan,) = after.complex_items
    assert scan.kind == "CorridorScan" and scan.replanned
    assert json.loads(scan.raw) == json.loads(mission.complex_items[0].raw)
    shots = [e.item for e in after.entries if e.item.command == Command.DO_SET_CAM_TRIGG_DIST]
    assert {i.param1 for i in shots} == {0.0, 25.0}


def test_the_api_plans_a_corridor_around_a_mast() -> None:
    """``corridor``: WGS84 in, metres east and north of the polyline's first vertex out."""
    line = [(float(a), float(b)) for a, b in _corridor_doc(FLYPAW)["polyline"]]
    frame = LocalFrame(*line[0])
    camera = CameraCalc.manual(25.0, 25.0, 30.0)
    options = CorridorOptions(50.0, photo_at_bends=True)
    r = corridor(line, camera, options, [_mast(frame)], clearance_m=5.0)
    assert r.cell_count == 2 and r.coverage >= 0.99
    assert not Polygon(_mast_local()).buffer(5.0 - 0.01).intersects(shapely.linestrings(r.path))
    check_items(list(r.items), [], zones=[_mast(frame)], clearance_m=5.0)
    # The length at 5 m/s and the 1 s stops where a cut corner would leave the free space.
    stops = [i for i in r.items if i.command == Command.NAV_WAYPOINT and i.param1 > 0]
    assert stops and all(i.param1 == 1.0 for i in stops)
    assert r.flight_time_s == pytest.approx(r.length_m / 5.0 + len(stops))
    with pytest.raises(MissionError, match="2 vertices"):
        corridor(line[:1], camera, options)
