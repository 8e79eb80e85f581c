"""Mission writers and readers: write, read back, compare (coordinates within 1e-7 degrees)."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from uav_planner.errors import MissionFileError, PlanningError
from uav_planner.geometry.workspace import Workspace
from uav_planner.io import (
    load_mission,
    local_map_doc,
    read_plan_items,
    write_geojson,
    write_local_map,
    write_plan,
)
from uav_planner.io.export import OUTPUT_SUFFIXES, write_mission
from uav_planner.items import RouteStyle, fence_items, rally_items, route_items
from uav_planner.mission import (
    DEFAULT_CLEARANCE_M,
    FinalAction,
    Flavour,
    GeoCircle,
    Mission,
    MissionItem,
    Ring,
)
from uav_planner.planning.planners import Planner
from uav_planner.vocabulary import Command, Frame, MissionType

TOL_DEG = 1e-7


def _site() -> Mission:
    """A mission with every feature: concave fence, polygons, circles, rally points."""
    lat0, lon0 = 53.5405, 9.9322
    d = 1e-3
    fence = (
        (lat0, lon0),
        (lat0, lon0 + 8 * d),
        (lat0 + 6 * d, lon0 + 8 * d),
        (lat0 + 6 * d, lon0 + 4 * d),
        (lat0 + 3 * d, lon0 + 4 * d),
        (lat0 + 3 * d, lon0),
    )
    zone_a = ((lat0 + d, lon0 + d), (lat0 + d, lon0 + 2 * d), (lat0 + 2 * d, lon0 + 1.5 * d))
    zone_b = (
        (lat0 + 0.5 * d, lon0 + 5 * d),
        (lat0 + 0.5 * d, lon0 + 6 * d),
        (lat0 + 2.5 * d, lon0 + 6 * d),
        (lat0 + 2.5 * d, lon0 + 5.8 * d),
        (lat0 + 0.7 * d, lon0 + 5.8 * d),
        (lat0 + 0.7 * d, lon0 + 5 * d),
    )
    return Mission(
        name="site",
        home=(lat0 + 0.3 * d, lon0 + 0.3 * d),
        goal=(lat0 + 5.5 * d, lon0 + 7.5 * d),
        altitude_m=42.5,
        clearance_m=4.0,
        fence=(fence,),
        no_fly=(zone_a, zone_b),
        no_fly_circles=(GeoCircle((lat0 + 4.5 * d, lon0 + 6 * d), 25.0),),
        origin=(lat0 + 0.3 * d, lon0 + 0.3 * d, 0.0),
        home_amsl_m=12.25,
        rally=((lat0 + 2 * d, lon0 + 3 * d, 20.0), (lat0 + 5 * d, lon0 + 5 * d, 25.0)),
    )


def _route(mission: Mission) -> np.ndarray:
    """A free route from start to goal: around the zones via the fence's inner corner."""
    lat0, lon0, d = 53.5405, 9.9322, 1e-3
    ws = Workspace.from_mission(mission)
    route = np.array(
        [
            mission.home,
            (lat0 + 2.8 * d, lon0 + 0.8 * d),
            (lat0 + 2.8 * d, lon0 + 4.3 * d),
            (lat0 + 5.5 * d, lon0 + 4.3 * d),
            mission.goal,
        ]
    )
    assert ws.path_violations(ws.frame.to_local(route)) == []
    return route


def _same_rings(a: tuple[Ring, ...], b: tuple[Ring, ...]) -> None:
    """Same rings, vertex for vertex within 1e-7°, in the same or the reverse order."""
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        pa, pb = np.array(ra), np.array(rb)
        assert pa.shape == pb.shape
        shifts = [np.roll(q, k, axis=0) for q in (pb, pb[::-1]) for k in range(len(pb))]
        assert min(np.abs(pa - q).max() for q in shifts) < TOL_DEG


def _same_mission(a: Mission, b: Mission) -> None:
    assert a.name == b.name
    assert math.dist(a.home, b.home) < TOL_DEG
    assert math.dist(a.goal, b.goal) < TOL_DEG
    assert a.altitude_m == pytest.approx(b.altitude_m)
    assert a.clearance_m == pytest.approx(b.clearance_m)
    _same_rings(a.fence, b.fence)
    _same_rings(a.no_fly, b.no_fly)
    for ca, cb in zip(
        a.no_fly_circles + a.fence_circles, b.no_fly_circles + b.fence_circles, strict=True
    ):
        assert math.dist(ca.center, cb.center) < TOL_DEG
        assert ca.radius_m == pytest.approx(cb.radius_m)
    assert len(a.rally) == len(b.rally)
    for ra, rb in zip(a.rally, b.rally, strict=True):
        assert math.dist(ra[:2], rb[:2]) < TOL_DEG and ra[2] == pytest.approx(rb[2])


def test_plan_round_trip_keeps_mission_and_items(tmp_path: Path) -> None:
    mission = _site()
    items = route_items(_route(mission), mission, style=RouteStyle(FinalAction.LAND))
    out = tmp_path / "site.plan"
    write_plan(out, mission, items)
    back = load_mission(out)
    _same_mission(mission, back)
    assert back.home_amsl_m == pytest.approx(mission.home_amsl_m)
    assert back.origin == (back.home[0], back.home[1], 0.0)
    mission_items, fence, rally = read_plan_items(out)
    assert len(mission_items) == len(items)
    for a, b in zip(items, mission_items, strict=True):
        assert (a.command, a.frame, a.x, a.y, a.autocontinue) == (
            b.command,
            b.frame,
            b.x,
            b.y,
            b.autocontinue,
        )
        for pa, pb in zip(
            (a.z, a.param1, a.param2, a.param3, a.param4),
            (b.z, b.param1, b.param2, b.param3, b.param4),
            strict=True,
        ):
            assert (math.isnan(pa) and math.isnan(pb)) or pa == pytest.approx(pb)
    assert fence == fence_items(mission)
    assert rally == rally_items(mission)
    assert {it.mission_type for it in fence} == {MissionType.FENCE}
    assert {it.mission_type for it in rally} == {MissionType.RALLY}


def test_plan_file_has_what_qgc_and_mavsdk_require(tmp_path: Path) -> None:
    mission = _site()
    out = tmp_path / "site.plan"
    items = route_items(
        _route(mission),
        mission,
        style=RouteStyle(final_action=FinalAction.RTL, flavour=Flavour.PX4),
    )
    write_plan(out, mission, items, flavour=Flavour.PX4)
    doc = json.loads(out.read_text())  # strict JSON: no NaN tokens
    assert "NaN" not in out.read_text()
    assert (doc["fileType"], doc["version"]) == ("Plan", 1)
    assert doc["groundStation"]
    m = doc["mission"]
    assert m["version"] == 2 and m["firmwareType"] == 12
    assert {"vehicleType", "cruiseSpeed", "hoverSpeed", "plannedHomePosition"} <= m.keys()
    assert m["plannedHomePosition"] == [*mission.home, mission.home_amsl_m]
    ids = [it["doJumpId"] for it in m["items"]]
    assert ids == list(range(1, len(ids) + 1))
    for it in m["items"]:
        assert it["type"] == "SimpleItem" and len(it["params"]) == 7
        assert isinstance(it["autoContinue"], bool)
    takeoff, *_, rtl = m["items"]
    assert takeoff["frame"] == 3 and takeoff["params"][3] is None  # NaN yaw → null
    assert (takeoff["AltitudeMode"], takeoff["Altitude"]) == (1, mission.altitude_m)
    assert "AMSLAltAboveTerrain" in takeoff
    assert (rtl["command"], rtl["frame"]) == (Command.NAV_RETURN_TO_LAUNCH, Frame.MISSION)
    fence = doc["geoFence"]
    assert fence["version"] == 2
    assert [p["inclusion"] for p in fence["polygons"]] == [True, False, False]
    assert all(p["version"] == 1 and p["fenceAction"] == 2 for p in fence["polygons"])
    assert fence["circles"][0]["circle"]["radius"] == 25.0
    assert doc["rallyPoints"]["version"] == 2 and len(doc["rallyPoints"]["points"]) == 2
    assert doc["uavPlanner"]["clearance_m"] == 4.0


def test_plan_without_extension_key_reads_goal_and_altitude_from_items(tmp_path: Path) -> None:
    mission = _site()
    out = tmp_path / "site.plan"
    write_plan(
        out, mission, route_items(_route(mission), mission, style=RouteStyle(FinalAction.LAND))
    )
    doc = json.loads(out.read_text())
    del doc["uavPlanner"]  # what is left after QGroundControl saves the file again
    out.write_text(json.dumps(doc))
    back = load_mission(out)
    assert math.dist(back.goal, mission.goal) < TOL_DEG  # the LAND item
    assert back.altitude_m == mission.altitude_m  # the last item above 0 m
    # Without the key the file gives no clearance: the stated default, never 0 m.
    assert (back.clearance_m, back.clearance_source) == (DEFAULT_CLEARANCE_M, "default")


def test_ardupilot_plan_leaves_home_to_planned_home_position(tmp_path: Path) -> None:
    mission = _site()
    items = route_items(_route(mission), mission, style=RouteStyle(flavour=Flavour.ARDUPILOT))
    out = tmp_path / "apm.plan"
    write_plan(out, mission, items, flavour=Flavour.ARDUPILOT)
    doc = json.loads(out.read_text())
    assert doc["mission"]["firmwareType"] == 3
    assert len(doc["mission"]["items"]) == len(items) - 1
    back, _, _ = read_plan_items(out, flavour=Flavour.ARDUPILOT)
    assert back[0] == items[0]
    assert [(it.command, it.x, it.y) for it in back] == [(it.command, it.x, it.y) for it in items]


def test_plan_writer_refuses_a_route_through_a_zone(tmp_path: Path) -> None:
    mission = _site()
    out = tmp_path / "bad.plan"
    with pytest.raises(PlanningError, match="leaves the free space"):
        write_plan(out, mission, route_items(np.array([mission.home, mission.goal]), mission))
    assert not out.exists()


def test_write_mission_checks_in_the_results_workspace(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    result = Planner("shortest").plan(_site())
    assert result.success

    build = Workspace.from_mission

    def build_again(cls: type[Workspace], mission: Mission) -> Workspace:
        # Only the independent item check (geometry.safety.check_items) builds its own.
        assert mission.name == "check", "the planning workspace was built again"
        return build(mission)

    monkeypatch.setattr(Workspace, "from_mission", classmethod(build_again))
    for suffix in OUTPUT_SUFFIXES:
        assert write_mission(tmp_path / f"site{suffix}", result).stat().st_size > 0
    # Its check still refuses: the same workspace with a zone across the route.
    mid = tuple(result.smoothed_path[len(result.smoothed_path) // 2])
    result.workspace.add_zone((mid, 5.0))
    with pytest.raises(PlanningError, match="leaves the free space"):
        write_plan(
            tmp_path / "blocked.plan",
            result.mission,
            route_items(result.waypoints()[:, :2], result.mission),
            workspace=result.workspace,
        )


def test_plan_reader_refuses_to_upload_a_route_through_a_zone(tmp_path: Path) -> None:
    mission = _site()
    out = tmp_path / "site.plan"
    write_plan(out, mission, route_items(_route(mission), mission))
    doc = json.loads(out.read_text())
    # Drop the detour: the takeoff now goes straight for the goal.
    doc["mission"]["items"] = [doc["mission"]["items"][0], *doc["mission"]["items"][4:]]
    out.write_text(json.dumps(doc))
    # ArduPilot takes off where it is: the first leg is from home to item 2 (the goal's).
    with pytest.raises(
        MissionFileError, match=r"mission.items: safety check failed: leg 0 of 2 \(home → item 2\)"
    ):
        read_plan_items(out)


def test_complex_items_without_their_items_are_refused_naming_the_kind(tmp_path: Path) -> None:
    mission = _site()
    out = tmp_path / "site.plan"
    write_plan(out, mission, route_items(_route(mission), mission))
    doc = json.loads(out.read_text())
    scan = {"type": "ComplexItem", "complexItemType": "StructureScan", "version": 3}
    doc["mission"]["items"].insert(1, scan)
    out.write_text(json.dumps(doc))
    with pytest.raises(
        MissionFileError,
        match=r"site.plan: mission.items\[1\]: a structure scan \(StructureScan\): "
        r"QGroundControl generates its items",
    ):
        read_plan_items(out)
    with pytest.raises(MissionFileError, match=r"mission.items\[1\]"):
        load_mission(out)


def test_has_position_covers_nav_commands_with_a_location_only() -> None:
    assert MissionItem(19, 6, 1, 1).has_position  # LOITER_TIME
    assert MissionItem(84, 3, 1, 1).has_position  # VTOL_TAKEOFF, a float frame read back
    assert not MissionItem(178, 2, 1, 1).has_position  # DO_CHANGE_SPEED
    assert not MissionItem(16, 6, 0, 0).has_position  # no coordinates
    assert not MissionItem(20, 6, 1, 1).has_position  # RETURN_TO_LAUNCH flies home, not to x/y
    assert not MissionItem(16, 1, 1, 1).has_position  # a local frame's metres


def test_geojson_round_trip(tmp_path: Path) -> None:
    mission = _site()
    route = _route(mission)
    waypoints = np.c_[route, np.full(len(route), mission.altitude_m)]
    out = tmp_path / "site.geojson"
    write_geojson(out, mission, waypoints)
    back = load_mission(out)
    _same_mission(mission, back)
    doc = json.loads(out.read_text())
    line = next(f for f in doc["features"] if f["properties"]["role"] == "route")
    assert line["geometry"]["type"] == "LineString"
    got = np.array(line["geometry"]["coordinates"])
    assert np.abs(got[:, [1, 0, 2]] - waypoints).max() < TOL_DEG  # lon, lat, alt order
    for f in doc["features"]:
        if f["geometry"]["type"] == "Polygon":
            ring = f["geometry"]["coordinates"][0]
            assert ring[0] == ring[-1] and shapely.is_ccw(shapely.LinearRing(ring))


def test_geojson_writer_refuses_a_route_through_a_zone(tmp_path: Path) -> None:
    mission = _site()
    wp = np.array([[*mission.home, 30.0], [*mission.goal, 30.0]])
    with pytest.raises(PlanningError):
        write_geojson(tmp_path / "bad.geojson", mission, wp)
    assert not (tmp_path / "bad.geojson").exists()


def test_geojson_fence_hole_becomes_a_no_fly_zone(tmp_path: Path) -> None:
    outer = [[9.0, 53.0], [9.01, 53.0], [9.01, 53.01], [9.0, 53.01], [9.0, 53.0]]
    hole = [[9.004, 53.004], [9.006, 53.004], [9.006, 53.006], [9.004, 53.006], [9.004, 53.004]]
    doc = {
        "type": "FeatureCollection",
        "properties": {"clearance_m": 2},
        "features": [
            {
                "type": "Feature",
                "properties": {"role": "fence"},
                "geometry": {"type": "MultiPolygon", "coordinates": [[outer, hole]]},
            },
            {
                "type": "Feature",
                "properties": {"role": "start"},
                "geometry": {"type": "Point", "coordinates": [9.001, 53.001, 5.0]},
            },
            {
                "type": "Feature",
                "properties": {"role": "goal"},
                "geometry": {"type": "Point", "coordinates": [9.009, 53.009]},
            },
        ],
    }
    path = tmp_path / "hole.json"
    path.write_text(json.dumps(doc))
    m = load_mission(path)
    assert len(m.fence) == 1 and len(m.no_fly) == 1
    assert m.home == (53.001, 9.001)
    assert m.no_fly[0][0] == (53.004, 9.004)
    assert m.clearance_m == 2.0


def test_local_map_round_trip(tmp_path: Path) -> None:
    root = Path(__file__).resolve().parents[1]
    src = root / "missions" / "bench" / "medium_1.json"
    mission = load_mission(src)
    out = tmp_path / "medium_1.json"
    write_local_map(out, local_map_doc(mission))
    back = load_mission(out)
    _same_mission(mission, back)
    assert back.origin == mission.origin and back.category == mission.category
    raw, again = json.loads(src.read_text()), json.loads(out.read_text())
    assert np.abs(np.array(raw["fence"]) - np.array(again["fence"])).max() < 1e-6  # metres
    assert np.abs(np.array(raw["start"]) - np.array(again["start"])).max() < 1e-6


def test_overrides_replace_file_values(tmp_path: Path) -> None:
    mission = _site()
    out = tmp_path / "site.plan"
    write_plan(out, replace(mission), route_items(_route(mission), mission))
    m = load_mission(out, clearance_m=1.5, altitude_m=60.0, goal=(53.5445, 9.9392))
    assert (m.clearance_m, m.altitude_m, m.goal) == (1.5, 60.0, (53.5445, 9.9392))


@st.composite
def sites(draw: st.DrawFn) -> Mission:
    """A random site: a fence of 10 × 6 units (a unit 0.0002-0.002°) anywhere in ±50° latitude.

    The fence is rectangular, with 1-2 rectangular no-fly zones and a circle in its upper part,
    start and goal in its lower corners (the straight leg between them is free) and 0-2 rally
    points on that leg.
    """
    lat0 = draw(st.floats(-50.0, 50.0))
    lon0 = draw(st.floats(-179.0, 178.9))
    d = draw(st.floats(2e-4, 2e-3))

    def at(x: float, y: float) -> tuple[float, float]:
        return (lat0 + y * d, lon0 + x * d)

    def rect(x0: float, y0: float, w: float, h: float) -> Ring:
        return (at(x0, y0), at(x0 + w, y0), at(x0 + w, y0 + h), at(x0, y0 + h))

    unit = st.floats(0.0, 1.0)
    zones = tuple(
        rect(2 + 2.5 * draw(unit), 2.5 + draw(unit), 0.3 + draw(unit), 0.3 + draw(unit))
        for _ in range(draw(st.integers(1, 2)))
    )
    rally = tuple((*at(1 + 8 * draw(unit), 0.5), draw(st.floats(10.0, 80.0))) for _ in range(2))
    return Mission(
        name=draw(st.text("abcdefghijklmnopqrstuvwxyz0123456789_-", min_size=1, max_size=12)),
        home=at(0.5, 0.5),
        goal=at(9.5, 0.5),
        altitude_m=draw(st.floats(5.0, 120.0)),
        clearance_m=draw(st.floats(0.0, 5.0)),
        fence=(rect(0, 0, 10, 6),),
        no_fly=zones,
        no_fly_circles=(GeoCircle(at(8.5, 4.5), draw(st.floats(1.0, 0.4 * d * 111e3))),),
        rally=rally[: draw(st.integers(0, 2))],
    )


@settings(max_examples=30)
@given(mission=sites())
def test_plan_and_geojson_read_back_what_was_written(
    tmp_path_factory: pytest.TempPathFactory, mission: Mission
) -> None:
    out = tmp_path_factory.mktemp("rt")
    route = np.array([mission.home, mission.goal])
    write_plan(out / "m.plan", mission, route_items(route, mission))
    _same_mission(mission, load_mission(out / "m.plan"))
    write_geojson(out / "m.geojson", mission, np.c_[route, [mission.altitude_m] * 2])
    _same_mission(mission, load_mission(out / "m.geojson"))
