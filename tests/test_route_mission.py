"""Whole missions: every leg routed around the zones, every item of the user's list kept."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon

from uav_planner.bench.corpus import lost_items
from uav_planner.errors import MissionError, PlanningError
from uav_planner.geometry.frames import LocalFrame
from uav_planner.mission import Entry, GeoCircle, Mission, MissionItem, deg_e7
from uav_planner.planning.missions import TOUCH_GAP_M, route_mission
from uav_planner.planning.planners import Planner
from uav_planner.track import jump_target, legs
from uav_planner.vocabulary import Command, Frame

HOME = (47.0, 8.0)
FRAME = LocalFrame(HOME[0], HOME[1], 0.0)
REL = Frame.GLOBAL_RELATIVE_ALT_INT


def _ll(x: float, y: float) -> tuple[float, float]:
    lat, lon = FRAME.to_geo(np.array([[x, y]]))[0]
    return float(lat), float(lon)


def _wp(x: float, y: float, z: float = 40.0, radius: float = 2.0) -> MissionItem:
    lat, lon = _ll(x, y)
    return MissionItem(
        Command.NAV_WAYPOINT, REL, deg_e7(lat), deg_e7(lon), z, 0.0, radius, 0.0, math.nan
    )


def _box(x0: float, y0: float, x1: float, y1: float) -> tuple[tuple[float, float], ...]:
    return tuple(_ll(x, y) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1)))


CAMERA = MissionItem(206, Frame.MISSION, param1=25.0)  # DO_SET_CAM_TRIGG_DIST
SPEED = MissionItem(Command.DO_CHANGE_SPEED, Frame.MISSION, param1=1.0, param2=7.0, param3=-1.0)


def _mission(
    items: list[MissionItem], *zones: tuple[tuple[float, float], ...], **kw: object
) -> Mission:
    entries = tuple(Entry(it, label=f"mission.items[{i}]") for i, it in enumerate(items))
    last = next(it for it in reversed(items) if it.has_position)
    return Mission(
        "t", HOME, (last.lat, last.lon), entries=entries, no_fly=tuple(zones),
        clearance_m=kw.pop("clearance_m", 5.0), **kw,  # type: ignore[arg-type]
    )  # fmt: skip


def _survey() -> list[MissionItem]:
    return [
        MissionItem(Command.NAV_TAKEOFF, REL, 0, 0, 30.0),
        _wp(0, 200, 30),
        SPEED,
        CAMERA,
        _wp(400, 200, 50, radius=3.0),
        _wp(400, 0),
        MissionItem(Command.NAV_RETURN_TO_LAUNCH, Frame.MISSION),
    ]


def _local(item: MissionItem) -> np.ndarray:
    return np.asarray(FRAME.point_to_local((item.lat, item.lon)))


def _kept_in_order(before: Mission, after: Mission) -> None:
    """Every input item is in the output, in order and unchanged; the rest are waypoints."""
    labels = [e.label for e in after.entries if e.label]
    assert labels == [e.label for e in before.entries]
    originals = {e.label: e.item for e in before.entries}
    for e in after.entries:
        if e.label:
            if e.item.command != Command.DO_JUMP:
                assert e.item == originals[e.label]
        else:
            assert e.item.command == Command.NAV_WAYPOINT


def _gaps(mission: Mission, zones: list[Polygon]) -> list[float]:
    """The distance of each leg the routed items fly from the nearest zone, metres."""
    out = []
    for leg in legs(mission):
        a, b = (FRAME.point_to_local(p) for p in (leg.a, leg.b))
        line = LineString([a, b])
        out.append(min(z.distance(line) for z in zones))
    return out


def test_free_mission_is_kept_exactly() -> None:
    far = _box(1000, 1000, 1100, 1100)
    m = _mission(_survey(), far)
    r = route_mission(m, Planner("shortest"))
    assert r.mission.entries == m.entries
    assert all(leg.status == "kept" for leg in r.legs) and len(r.legs) == 4


def test_no_zone_is_nothing_to_avoid() -> None:
    m = _mission(_survey())
    r = route_mission(m, Planner("shortest"))
    assert r.nothing_to_avoid and r.mission.entries == m.entries
    assert any("nothing to avoid" in line for line in r.lines())
    assert r.to_dict()["nothing_to_avoid"] is True


@pytest.mark.parametrize("planner", ["shortest", "rrt-star"])
def test_crossing_legs_are_rerouted_and_items_kept(planner: str) -> None:
    zone, home_zone = _box(150, 150, 250, 260), _box(150, -50, 250, 50)
    m = _mission(_survey(), zone, home_zone)
    r = route_mission(m, Planner(planner, seed=3))
    _kept_in_order(m, r.mission)
    status = [(leg.kind, leg.status) for leg in r.legs]
    assert status == [("leg", "kept"), ("leg", "rerouted"), ("leg", "kept"), ("rtl", "rerouted")]
    polys = [Polygon(FRAME.to_local(np.asarray(z))) for z in (zone, home_zone)]
    assert min(_gaps(r.mission, polys)) >= 5.0 - 0.02
    # The detour inherits the leg: after the speed and camera items, the target's radius, its
    # frame, and altitudes between the two ends.
    labels = [e.label for e in r.mission.entries]
    first = labels.index("mission.items[3]") + 1
    target = labels.index("mission.items[4]")
    inserted = [e.item for e in r.mission.entries[first:target]]
    assert inserted and all(it.param2 == 3.0 and it.frame == REL for it in inserted)
    assert all(30.0 <= it.z <= 50.0 for it in inserted)
    assert [it.z for it in inserted] == sorted(it.z for it in inserted)
    # The return home: waypoints before the RTL, which stays the last item.
    assert r.mission.entries[-1].item.command == Command.NAV_RETURN_TO_LAUNCH
    assert r.mission.entries[-2].label == ""
    d = r.to_dict()
    assert d["rerouted"] == 2 and d["items_in"] == 7 and d["items_out"] == len(r.mission.entries)
    assert d["legs"][1]["added_m"] > 0 and d["clearance_source"] == "file"


def test_jumps_are_renumbered_to_the_same_item() -> None:
    items = _survey()
    items.insert(6, MissionItem(Command.DO_JUMP, Frame.MISSION, param1=4.0, param2=2.0))
    zone = _box(150, 150, 250, 260)
    m = _mission(items, zone)
    r = route_mission(m, Planner("shortest"))
    entries = r.mission.entries
    jump = next(e for e in entries if e.item.command == Command.DO_JUMP)
    target = jump_target(jump, len(entries))
    assert target is not None and entries[target].label == "mission.items[4]"


def _loop(last: MissionItem) -> list[MissionItem]:
    return [
        MissionItem(Command.NAV_TAKEOFF, REL, 0, 0, 30.0),
        _wp(0, 200),
        _wp(400, 200),
        MissionItem(Command.DO_JUMP, Frame.MISSION, param1=1.0, param2=3.0),
        last,
    ]


def test_a_jump_across_a_zone_flies_a_detour_its_last_pass_skips() -> None:
    zone = _box(150, 150, 250, 260)
    m = _mission(_loop(_wp(400, 0)), zone)
    r = route_mission(m, Planner("shortest"))
    assert [leg.status for leg in r.legs if leg.kind == "jump"] == ["rerouted"]
    assert not lost_items(m, r.mission)
    entries = r.mission.entries
    at = next(i for i, e in enumerate(entries) if e.label == "mission.items[3]")
    skip, back = entries[at + 1], next(e for e in entries[at + 2 :] if e.item.command == 177)
    # The user's jump lands on the detour; the last pass skips it to the item after it; the
    # detour ends with a jump to the user's own target.
    assert jump_target(entries[at], len(entries)) == at + 2
    to_skip, to_back = jump_target(skip, len(entries)), jump_target(back, len(entries))
    assert to_skip is not None and entries[to_skip].label == "mission.items[4]"
    assert to_back is not None and entries[to_back].label == "mission.items[1]"
    assert skip.item.param2 == back.item.param2 == -1  # forever, ArduPilot's way
    poly = Polygon(FRAME.to_local(np.asarray(zone)))
    assert min(_gaps(r.mission, [poly])) >= 5.0 - 0.02


def test_a_last_jump_across_a_zone_is_refused() -> None:
    items = _loop(_wp(400, 0))[:4]
    m = _mission(items, _box(150, 150, 250, 260))
    with pytest.raises(PlanningError, match=r"mission.items\[3\].*add an item after it") as info:
        route_mission(m, Planner("shortest"))
    assert info.value.exit_code == 1


def test_a_waypoint_inside_a_zone_is_named() -> None:
    items = [MissionItem(Command.NAV_TAKEOFF, REL, 0, 0, 30.0), _wp(0, 200), _wp(200, 200)]
    m = _mission(items, _box(150, 150, 250, 260))
    with pytest.raises(MissionError, match=r"mission.items\[2\].*inside no-fly zone 0") as info:
        route_mission(m, Planner("shortest"))
    assert info.value.exit_code == 2


def test_a_waypoint_within_the_clearance_is_kept_with_a_warning() -> None:
    items = [
        MissionItem(Command.NAV_TAKEOFF, REL, 0, 0, 30.0),
        _wp(0, 200),
        _wp(147, 200),  # 3 m from the zone, inside the 5 m clearance
        _wp(400, 200),
    ]
    zone = _box(150, 150, 250, 260)
    m = _mission(items, zone)
    r = route_mission(m, Planner("shortest"))
    _kept_in_order(m, r.mission)
    assert any("mission.items[2]" in w and "within the 5 m clearance" in w for w in r.warnings)
    poly = Polygon(FRAME.to_local(np.asarray(zone)))
    gaps = _gaps(r.mission, [poly])
    assert min(gaps) > 0  # never touches
    # Away from the kept waypoint the clearance holds: every routed vertex but it keeps 5 m.
    kept = _local(items[2])
    for e in r.mission.entries:
        if e.item.has_position and not np.allclose(_local(e.item), kept, atol=0.01):
            near = np.linalg.norm(_local(e.item) - kept) < 5.2
            assert near or poly.distance(LineString([_local(e.item)] * 2)) >= 5.0 - 0.02


def test_a_zero_clearance_still_never_touches() -> None:
    zone = _box(150, 150, 250, 260)
    m = _mission(_survey(), zone, clearance_m=0.0)
    r = route_mission(m, Planner("shortest"))
    poly = Polygon(FRAME.to_local(np.asarray(zone)))
    assert min(_gaps(r.mission, [poly])) >= TOUCH_GAP_M - 1e-3
    assert r.clearance_m == TOUCH_GAP_M and any("touches" in w for w in r.warnings)


def test_the_readme_example_routes_the_real_sample(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """README's worked example: MAVSDK's sample survey around four obstacles."""
    from uav_planner.bench.corpus import closest_approach
    from uav_planner.cli import main
    from uav_planner.io import add_no_fly, read_mission

    examples = Path(__file__).resolve().parents[1] / "missions" / "examples"
    plan, zones = examples / "mavsdk_survey.plan", examples / "mavsdk_survey_obstacles.geojson"
    out = tmp_path / "routed.plan"
    argv = ["plan", str(plan), "--no-fly", str(zones), "--clearance", "1.5", "--out", str(out),
            "--json"]  # fmt: skip
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["rerouted"] == 1 and report["items_in"] == 44
    # The survey holds a tree, the corridor scan meets two obstacles: both are planned anew;
    # the return home crosses the last obstacle.
    assert report["surveys_replanned"] == ["mission.items[1]", "mission.items[2]"]
    assert {leg["kind"] for leg in report["legs"] if leg["status"] == "rerouted"} == {"rtl"}
    after = read_mission(out)
    assert after.info.firmware_type == 12 and after.info.vehicle_type == 2
    assert after.no_fly == ()  # the written plan keeps the input's (empty) geofence
    # Every item but the replanned patterns' is kept; no leg comes near the obstacles.
    mission = add_no_fly(read_mission(plan, clearance_m=1.5), zones)
    route = route_mission(mission, Planner("neural-informed-rrt-star", seed=0))
    assert lost_items(mission, route.mission, route.regenerated) == []
    assert closest_approach(add_no_fly(replace(after, clearance_m=1.5), zones)) >= 1.5 - 0.02


def test_the_routed_mission_is_plotted_and_recorded(tmp_path: Path) -> None:
    from uav_planner.viz.plot import plot_route
    from uav_planner.viz.record import record_route

    m = _mission(_survey(), _box(150, 150, 250, 260))
    r = route_mission(m, Planner("shortest"))
    before, after = r.tracks()
    assert len(after) == len(before) + sum(leg.inserted for leg in r.legs)
    png, rrd = tmp_path / "r.png", tmp_path / "r.rrd"
    plot_route(r, png)
    record_route(r, rrd)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert rrd.stat().st_size > 1000 and not list(tmp_path.glob("*.tmp*"))


def test_a_survey_with_a_zone_inside_is_planned_anew(tmp_path: Path) -> None:
    """A real QGC survey with a mast inside its area: the survey is replanned round it."""
    from uav_planner.bench.corpus import closest_approach
    from uav_planner.io import read_mission

    src = Path(__file__).parent / "data" / "real" / "plan" / "sky_mission__survey.plan"
    m = read_mission(src)
    group = next(e.group for e in m.entries if e.group is not None)
    inside = [
        (e.item.lat, e.item.lon) for e in m.entries if e.group == group and e.item.has_position
    ]
    centre = np.mean(np.asarray(inside), axis=0)
    mast = GeoCircle((float(centre[0]), float(centre[1])), 8.0)
    zoned = replace(m, no_fly_circles=(mast,))
    r = route_mission(zoned, Planner("shortest"))
    assert r.regenerated == (group,)
    assert any("planned anew around the zones" in w for w in r.warnings)
    assert lost_items(zoned, r.mission, r.regenerated) == []
    assert closest_approach(r.mission) >= r.clearance_m - 0.02
