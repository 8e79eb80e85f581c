"""In-flight replanning (planning/replan.py): remaining missions, the exit leg, no-route answers."""

from __future__ import annotations

import tracemalloc
from dataclasses import replace

import numpy as np
import pytest

import uav_planner as up
from uav_planner.errors import MissionError, OptionsError
from uav_planner.geometry.workspace import RouteError
from uav_planner.mission import FinalAction, Flavour, GeoCircle, LatLon, Mission
from uav_planner.planning.replan import ExitLeg, check_exit, shortest_exit
from uav_planner.shipped import shipped_path
from uav_planner.vocabulary import Command


@pytest.fixture(scope="module")
def mission() -> Mission:
    # A 2 m clearance, so that a vehicle can be inside a clearance but outside the zone.
    return replace(
        up.load_mission(shipped_path("missions", "bench", "sparse_1.json")), clearance_m=2.0
    )


@pytest.fixture(scope="module")
def planner() -> up.Planner:
    return up.Planner("rrt-star", iterations=1500, seed=0)


def _geo(r: up.Replanner, xy: np.ndarray) -> LatLon:
    lat, lon = r.workspace.frame.to_geo(np.asarray(xy, dtype=np.float64)[None])[0]
    return float(lat), float(lon)


def _open_point(ws: up.Workspace) -> np.ndarray:
    """A point with 15 m of free space all round, metres."""
    inner = ws.planning_free.buffer(-15.0)
    assert not inner.is_empty
    return np.asarray(inner.representative_point().coords[0], dtype=np.float64)


def _replan(r: up.Replanner, **kw: object) -> up.Replan:
    out = r.replan(**kw)  # type: ignore[arg-type]
    assert isinstance(out, up.Replan), getattr(out, "reason", out)
    return out


@pytest.mark.parametrize("flavour", list(Flavour))
def test_on_the_ground_the_whole_mission_from_home(
    mission: Mission, planner: up.Planner, flavour: Flavour
) -> None:
    r = up.Replanner(mission, planner)
    out = _replan(r, position=mission.home, airborne=False, flavour=flavour)
    first = 1 if flavour is Flavour.ARDUPILOT else 0
    assert out.current == first and out.items[first].command == Command.NAV_TAKEOFF
    assert out.items[-1].command == Command.NAV_LAND and out.exit is None
    assert not r.workspace.path_violations(out.path)
    assert np.allclose(out.path[0], r.workspace.frame.point_to_local(mission.home))


def test_a_zone_across_the_route_is_flown_around_from_where_the_vehicle_is(
    mission: Mission, planner: up.Planner
) -> None:
    r = up.Replanner(mission, planner, lookahead_s=1.0)
    path = _replan(r, position=mission.home, airborne=False).path
    ws = r.workspace
    # The vehicle 30 % along the route, flying at 5 m/s along its leg; a zone on the route ahead.
    cum = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    at = np.interp(0.3 * cum[-1], cum, np.arange(len(cum)))
    i = int(at)
    here = path[i] + (at - i) * (path[i + 1] - path[i])
    heading = (path[i + 1] - path[i]) / np.hypot(*(path[i + 1] - path[i]))
    ahead = np.array(
        [np.interp(0.6 * cum[-1], cum, path[:, k]) for k in range(2)], dtype=np.float64
    )
    zid = r.add_zone(GeoCircle(_geo(r, ahead), 6.0))
    assert ws.path_violations(path), "the zone must cross the old route"
    out = _replan(r, position=_geo(r, here), velocity=5.0 * heading, flavour=Flavour.ARDUPILOT)
    assert out.current == 2 and out.items[2].command == Command.NAV_WAYPOINT
    assert not ws.path_violations(out.path)
    assert np.allclose(out.path[0], here, atol=1e-6)
    # The first new waypoint is 1 s ahead along the leg the vehicle flies.
    assert np.allclose(out.path[1], here + 5.0 * heading, atol=1e-6)
    r.remove_zone(zid)
    assert not ws.path_violations(path)


@pytest.mark.parametrize("offset", [4.0, 1.5], ids=["in-clearance", "in-zone"])
def test_inside_a_new_clearance_the_route_first_leaves_it_by_the_shortest_way(
    mission: Mission, planner: up.Planner, offset: float
) -> None:
    r = up.Replanner(mission, planner)
    ws = r.workspace
    here = _open_point(ws)
    # A 3 m circle whose centre is `offset` north: the vehicle within its 2 m clearance, or in it.
    center = here + np.array([0.0, offset])
    zid = r.add_zone(GeoCircle(_geo(r, center), 3.0))
    out = _replan(r, position=_geo(r, here), flavour=Flavour.PX4)
    leg = out.exit
    assert leg is not None and leg.zones == (zid,)
    # Straight away from the zone to the edge of its clearance (plus the margins).
    reach = 3.0 + ws.clearance_m - offset
    assert reach <= leg.length_m <= reach + 0.7
    # Away from the zone, give or take the facets of its polygonal clearance (chords of 22.5°).
    away = (leg.end - leg.start) / leg.length_m
    assert float(away @ np.array([0.0, -1.0])) > np.cos(np.radians(12.0))
    assert np.allclose(out.path[0], here) and np.allclose(out.path[1], leg.end)
    assert not ws.path_violations(out.path[1:])
    assert ws.path_violations(out.path[:2]), "the exit leg itself is inside the clearance"


def test_an_exit_leg_that_goes_deeper_is_refused(mission: Mission, planner: up.Planner) -> None:
    r = up.Replanner(mission, planner)
    ws = r.workspace
    here = _open_point(ws)
    zid = r.add_zone(GeoCircle(_geo(r, here + np.array([0.0, 4.0])), 3.0))
    honest = shortest_exit(ws, here)
    check_exit(ws, honest)
    # Out through the zone's far side: nearer first, then away; the check sees the dip.
    far = ExitLeg(here, here + np.array([0.0, 4.0 + 3.0 + ws.clearance_m + 0.3]), (zid,))
    with pytest.raises(RouteError, match="deeper"):
        check_exit(ws, far)
    # A way out that ends in another zone's clearance is refused too.
    other = r.add_zone(GeoCircle(_geo(r, honest.end + np.array([0.0, -0.5])), 1.0))
    with pytest.raises(RouteError, match=f"zone {other}|not free"):
        check_exit(ws, honest)


def test_no_route_says_why_and_what_to_do(mission: Mission, planner: up.Planner) -> None:
    r = up.Replanner(mission, planner, fallback=FinalAction.RTL)
    r.add_zone(GeoCircle(mission.goal, 8.0))
    out = r.replan(mission.home, airborne=False)
    assert isinstance(out, up.NoRoute) and out.action is FinalAction.RTL
    assert "goal" in out.reason and "no-fly zone" in out.reason and "\n" not in out.reason


def test_options_are_checked(mission: Mission, planner: up.Planner) -> None:
    with pytest.raises(OptionsError, match="fallback"):
        up.Replanner(mission, planner, fallback=FinalAction.LAND)
    with pytest.raises(OptionsError, match="lookahead"):
        up.Replanner(mission, planner, lookahead_s=-1.0)
    with pytest.raises(OptionsError, match="speed"):
        up.Replanner(mission, planner, style=up.RouteStyle(speed_m_s=12.0))


def test_the_style_shapes_the_items(mission: Mission, planner: up.Planner) -> None:
    style = up.RouteStyle(FinalAction.LOITER, acceptance_radius_m=3.5, flavour=Flavour.PX4)
    r = up.Replanner(mission, planner, style=style)
    out = r.replan(mission.home, airborne=False)
    assert isinstance(out, up.Replan)
    assert out.items[0].command == Command.NAV_TAKEOFF  # PX4: no home item
    assert out.items[-1].command == Command.NAV_LOITER_UNLIM
    assert {it.param2 for it in out.items if it.command == Command.NAV_WAYPOINT} == {3.5}
    # The vehicle's heartbeat decides the layout.
    home_first = r.replan(mission.home, airborne=False, flavour=Flavour.ARDUPILOT)
    assert isinstance(home_first, up.Replan) and home_first.items[1] == out.items[0]


def test_a_backup_planner_is_tried_when_the_first_finds_nothing(
    mission: Mission, planner: up.Planner
) -> None:
    hopeless = up.Planner("rrt-star", iterations=1, seed=0, exact_floor=False)
    ws = up.Workspace.from_mission(mission)
    assert ws.summary(ws.mission_query(mission)).start_sees_goal is False
    out = _replan(up.Replanner(mission, hopeless, backup=planner), position=mission.home)
    assert out.result.planner == "rrt-star" and out.result.search.iterations > 1
    none = up.Replanner(mission, hopeless, backup=hopeless).replan(mission.home)
    assert isinstance(none, up.NoRoute)
    assert none.reason.count("rrt-star found none in 1 iterations") == 2


def test_the_first_new_waypoint_sits_at_the_vehicles_current_index(
    mission: Mission, planner: up.Planner
) -> None:
    r = up.Replanner(mission, planner, lookahead_s=0.0)
    path = _replan(r, position=mission.home, airborne=False).path
    here = _geo(r, path[1])
    plain = _replan(r, position=here, flavour=Flavour.ARDUPILOT)
    padded = _replan(r, position=here, flavour=Flavour.ARDUPILOT, current_seq=6)
    assert plain.current == 2 and padded.current == 6
    assert len(padded.items) == len(plain.items) + 4
    assert padded.items[2:7] == [plain.items[2]] * 5 and padded.items[7:] == plain.items[3:]
    # Nothing to pad when the vehicle's index is at or before the first new waypoint.
    assert _replan(r, position=here, flavour=Flavour.PX4, current_seq=1).current == 1


def test_the_route_starts_where_the_vehicle_will_be_when_it_takes_effect(
    mission: Mission, planner: up.Planner
) -> None:
    r = up.Replanner(mission, planner, lookahead_s=0.0)
    ws = r.workspace
    here = _open_point(ws)
    # A 3 m circle 9 m north: free now (9 - 3 > 2 m), inside its clearance after 0.5 s at 10 m/s.
    r.add_zone(GeoCircle(_geo(r, here + np.array([0.0, 9.0])), 3.0))
    assert ws.points_free(here[None])[0]
    north = np.array([0.0, 10.0])
    out = _replan(r, position=_geo(r, here), velocity=north, latency_s=0.5)
    assert out.exit is not None and np.allclose(out.exit.start, here + 0.5 * north)
    assert np.allclose(out.path[0], here + 0.5 * north)
    # Not where it would only get through the zone: then from where it was reported.
    late = _replan(r, position=_geo(r, here), velocity=north, latency_s=1.5)
    assert late.exit is None and np.allclose(late.path[0], here)


@pytest.mark.parametrize(
    "position", [(95.0, 8.5), (float("nan"), 8.5), (0.0, 0.0), (-47.0, -171.0)]
)
def test_a_position_that_cannot_be_true_gets_the_safe_action(
    mission: Mission, planner: up.Planner, position: LatLon
) -> None:
    # Latitude 95°, NaN, a GPS fix at 0,0 before the estimate converged, and the mission's
    # antipode (whose east and north in the mission's tangent plane fold back onto the fence).
    r = up.Replanner(mission, planner, fallback=FinalAction.RTL)
    out = r.replan(position)
    assert isinstance(out, up.NoRoute) and out.action is FinalAction.RTL
    assert "not a latitude and longitude" in out.reason or "cannot be true" in out.reason


def test_the_exit_leg_from_far_outside_the_fence_is_checked_in_bounded_memory(
    mission: Mission, planner: up.Planner
) -> None:
    # 300 km outside the fence: sampled every centimetre this was 3e7 points (about 1 GB).
    r = up.Replanner(mission, planner)
    ws = r.workspace
    _, y0, x1, y1 = ws.fence.bounds
    here = np.array([x1 + 300_000.0, (y0 + y1) / 2])
    tracemalloc.start()
    try:
        out = r.replan(_geo(r, here))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 50 * 2**20
    assert isinstance(out, up.Replan) and out.exit is not None
    assert out.exit.zones[-1] == -1 and 299_000 < out.exit.length_m < 301_000


def test_a_huge_circle_and_a_nan_altitude_are_refused(
    mission: Mission, planner: up.Planner
) -> None:
    r = up.Replanner(mission, planner)
    with pytest.raises(MissionError, match="radius"):
        r.add_zone(GeoCircle(mission.home, 1e300))
    with pytest.raises(OptionsError, match="altitude"):
        up.Replanner(mission, planner, altitude_m=float("nan"))
    with pytest.raises(MissionError, match="altitude"):
        up.Replanner(replace(mission, altitude_m=float("nan")), planner).replan(
            mission.home, airborne=False
        )


def test_with_home_0_0_the_replanner_refuses_rather_than_plan_5000_km_away(
    mission: Mission, planner: up.Planner
) -> None:
    # ArduPilot's HOME_POSITION without a position estimate; the module builds its mission
    # around it. The items came out 120 km from where the console said they were.
    with pytest.raises(MissionError, match=r"goal .* lies 5[0-9]{3} km from the mission's origin"):
        up.Replanner(replace(mission, home=(0.0, 0.0), origin=None), planner)


def test_every_replan_passes_the_item_check_in_wgs84(mission: Mission, planner: up.Planner) -> None:
    from uav_planner.geometry.safety import check_items
    from uav_planner.items import fence_items

    r = up.Replanner(mission, planner)
    zone = GeoCircle(_geo(r, _open_point(r.workspace)), 4.0)
    r.add_zone(zone)
    out = _replan(r, position=_geo(r, _open_point(r.workspace) + np.array([0.0, 9.0])))
    check_items(out.items, fence_items(mission), zones=[zone], clearance_m=2.0, current=out.current)
    # A zone the replanner was not told of makes its own check refuse: the check is of the items.
    with pytest.raises(up.PlanningError, match="safety check failed"):
        check_items(out.items, fence_items(mission), zones=[GeoCircle(mission.goal, 3.0)])


def test_on_the_ground_away_from_home_the_take_off_is_where_the_vehicle_stands(
    mission: Mission, planner: up.Planner
) -> None:
    # Found by benchmarks/fuzz_api.py: the take-off item stayed at the mission's home, so the
    # first leg (home → the first waypoint) was never planned and the item check refused it.
    r = up.Replanner(mission, planner)
    home = np.array(r.workspace.frame.point_to_local(mission.home))
    goal = np.array(r.workspace.frame.point_to_local(mission.goal))
    here = _geo(r, home + 0.3 * (goal - home))
    assert r.workspace.points_free(np.array([r.workspace.frame.point_to_local(here)]))[0]
    out = _replan(r, position=here, airborne=False, flavour=Flavour.PX4)
    take_off = out.items[0]
    assert take_off.command == Command.NAV_TAKEOFF
    assert (take_off.lat, take_off.lon) == pytest.approx(here, abs=1e-7)
