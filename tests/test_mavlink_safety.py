"""The route check before upload: legs inside the fence items, outside their exclusion zones."""

from __future__ import annotations

from dataclasses import replace

import pytest

from uav_planner.errors import MissionError, PlanningError
from uav_planner.geometry.safety import check_items, fence_zones, route_track
from uav_planner.items import RouteStyle, fence_items, route_items
from uav_planner.mission import FinalAction, Flavour, GeoCircle, Mission

FENCE = ((47.3970, 8.5440), (47.3970, 8.5480), (47.3990, 8.5480), (47.3990, 8.5440))
ZONE = ((47.3976, 8.5455), (47.3976, 8.5465), (47.3984, 8.5465), (47.3984, 8.5455))


@pytest.fixture
def mission() -> Mission:
    return Mission(
        name="s",
        home=(47.3980, 8.5445),
        goal=(47.3980, 8.5475),
        fence=(FENCE,),
        no_fly=(ZONE,),
        no_fly_circles=(GeoCircle((47.3973, 8.5470), 10.0),),
        home_amsl_m=488.0,
    )


def test_fence_zones_round_trip(mission: Mission) -> None:
    inside, outside, inside_c, outside_c = fence_zones(fence_items(mission))
    assert inside == [FENCE] and outside == [ZONE] and inside_c == []
    assert outside_c == [GeoCircle((47.3973, 8.547), 10.0)]


def test_bad_vertex_run_is_named(mission: Mission) -> None:
    items = fence_items(mission)
    with pytest.raises(MissionError, match="fence item 0"):
        fence_zones(items[:3])


def test_route_around_the_zone_passes(mission: Mission) -> None:
    wp = [mission.home, (47.3987, 8.5450), (47.3987, 8.5470), mission.goal]
    items = route_items(wp, mission, style=RouteStyle(flavour=Flavour.ARDUPILOT))
    # Home, three waypoints, the landing: ArduPilot takes off where it is (the take-off's
    # position is no leg's end).
    assert len(route_track(items)) == 1 + 3 + 1
    check_items(items, fence_items(mission))


def test_return_to_launch_is_a_leg_too(mission: Mission) -> None:
    """RTL flies straight home from the goal, here through the zone."""
    wp = [mission.home, (47.3987, 8.5450), (47.3987, 8.5470), mission.goal]
    items = route_items(
        wp, mission, style=RouteStyle(final_action=FinalAction.RTL, flavour=Flavour.ARDUPILOT)
    )
    with pytest.raises(PlanningError, match=r"leg 3 of 4 .*the return to launch, flown straight"):
        check_items(items, fence_items(mission))


def test_route_through_the_zone_is_stopped(mission: Mission) -> None:
    items = route_items(
        [mission.home, mission.goal], mission, style=RouteStyle(flavour=Flavour.PX4)
    )
    with pytest.raises(PlanningError, match=r"leg 0 of 2 .* nothing was uploaded"):
        check_items(items, fence_items(mission))
    check_items(items, [])  # nothing to check against


def test_route_leaving_the_fence_is_stopped(mission: Mission) -> None:
    items = route_items([mission.home, (47.3995, 8.5445)], replace(mission, no_fly=()))
    with pytest.raises(PlanningError, match="safety check failed"):
        check_items(items, fence_items(mission))


AROUND = [(47.3980, 8.5445), (47.3987, 8.5450), (47.3987, 8.5470), (47.3980, 8.5475)]


def test_more_zones_are_checked_too(mission: Mission) -> None:
    items = route_items(AROUND, mission, style=RouteStyle(flavour=Flavour.PX4))
    check_items(items, fence_items(mission))
    console = GeoCircle((47.3987, 8.5460), 5.0)  # on the leg between the two waypoints
    with pytest.raises(PlanningError, match="leg 1 of 4"):
        check_items(items, fence_items(mission), zones=[console])
    ring = ((47.3986, 8.5459), (47.3986, 8.5461), (47.3988, 8.5461), (47.3988, 8.5459))
    with pytest.raises(PlanningError, match="leg 1 of 4"):
        check_items(items, [], zones=[ring])


def test_in_flight_the_legs_start_where_the_vehicle_is(mission: Mission) -> None:
    # Take-off 0, waypoints 1-3, land 4.
    items = route_items(AROUND, mission, style=RouteStyle(flavour=Flavour.PX4))
    # From a vehicle south of the zone, straight to waypoint 2: through the zone.
    with pytest.raises(PlanningError, match="leg 0 of 3"):
        check_items(items, fence_items(mission), start=(47.3972, 8.5460), current=2)
    # From the vehicle north of it, the take-off leg is not flown again.
    check_items(items, fence_items(mission), start=(47.3987, 8.5462), current=2)


def test_items_120_km_off_are_refused(mission: Mission) -> None:
    # The route the module made with HOME_POSITION 0,0: 120 km from its fence.
    off = [(lat + 1.08, lon) for lat, lon in AROUND]
    items = route_items(off, replace(mission, home=off[0]))
    with pytest.raises(PlanningError, match="safety check failed: leg 0"):
        check_items(items, fence_items(mission))


def test_a_fence_further_than_the_check_converts_is_refused(mission: Mission) -> None:
    items = route_items(AROUND, mission, style=RouteStyle(flavour=Flavour.PX4))
    far = Mission("far", (0.0, 0.0), (0.0, 0.0), fence=(((0.0, 0.0), (0.0, 0.01), (0.01, 0.0)),))
    with pytest.raises(PlanningError, match=r"up to 5[0-9]{3} km apart"):
        check_items(items, fence_items(far))


def test_zones_far_from_the_track_change_no_verdict(monkeypatch: pytest.MonkeyPatch) -> None:
    """The check leaves out zones far from every leg; on a city its verdicts stay the same."""
    from pathlib import Path

    import numpy as np

    from uav_planner.bench.scale import city
    from uav_planner.geometry import safety
    from uav_planner.geometry.frames import LocalFrame
    from uav_planner.io.localmap import parse_local_map

    town = parse_local_map(Path("town.json"), city(6, 3_900_000))
    frame = LocalFrame(*town.frame_origin)
    fence = fence_items(town)
    rng = np.random.default_rng(3)
    routes = []
    for _ in range(30):
        a = rng.uniform(5, 355, 2)
        legs = frame.to_geo(np.array([a, a + rng.uniform(-20, 20, 2), a + rng.uniform(-20, 20, 2)]))
        routes.append(route_items([tuple(p) for p in legs], replace(town, home=tuple(legs[0]))))
    verdicts: dict[str, list[bool]] = {"near": [], "all": []}
    for key, near in (("near", safety._near_track), ("all", lambda g, *_: g)):
        monkeypatch.setattr(safety, "_near_track", near)
        for items in routes:
            try:
                check_items(items, fence, clearance_m=2.0)
                verdicts[key].append(True)
            except PlanningError:
                verdicts[key].append(False)
    assert verdicts["near"] == verdicts["all"]
    assert 0 < sum(verdicts["all"]) < 30  # both kinds of verdict were reached
