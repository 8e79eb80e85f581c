"""What a vehicle holds becomes one .plan: home, goal, zones and rally points from its items."""

from __future__ import annotations

from pathlib import Path

from uav_planner.io.qgc_plan import read_plan_items
from uav_planner.items import RouteStyle, route_items
from uav_planner.mavlink.download import vehicle_mission
from uav_planner.mission import Flavour, Mission, MissionItem
from uav_planner.vocabulary import Command, Frame, MissionType

HOME = (47.3977, 8.5456)


def test_a_vehicle_without_a_fence_still_makes_a_plan(tmp_path: Path) -> None:
    from uav_planner.io.qgc_plan import write_plan

    site = Mission("site", HOME, (47.3985, 8.5465), altitude_m=25.0, home_amsl_m=488.0)
    items = route_items(
        [HOME, (47.3980, 8.5460), site.goal], site, style=RouteStyle(flavour=Flavour.ARDUPILOT)
    )
    # As ArduPilot reads them back: home in frame 0, the rest in frame 3.
    held = [
        MissionItem(
            it.command, Frame.GLOBAL if k == 0 else Frame.GLOBAL_RELATIVE_ALT, it.x, it.y, it.z
        )
        for k, it in enumerate(items)
    ]
    rally = [
        MissionItem(
            Command.NAV_RALLY_POINT, 3, 473980000, 85450000, 20.0, mission_type=MissionType.RALLY
        )
    ]
    mission, out_items = vehicle_mission(held, [], rally, flavour=Flavour.ARDUPILOT)
    assert mission.home == (items[0].lat, items[0].lon) and mission.home_amsl_m == 488.0
    assert mission.goal == (items[-1].lat, items[-1].lon) and mission.altitude_m == 25.0
    assert mission.rally == ((47.398, 8.545, 20.0),)
    out = tmp_path / "back.plan"
    write_plan(out, mission, out_items, flavour=Flavour.ARDUPILOT)
    back, fence, _ = read_plan_items(out, flavour=Flavour.ARDUPILOT)
    assert [it.command for it in back] == [it.command for it in items] and not fence
    assert [(it.x, it.y) for it in back] == [(it.x, it.y) for it in items]


def test_a_fence_vertex_count_that_is_no_count_is_refused() -> None:
    import math

    import pytest

    from uav_planner.errors import MissionError

    for count in (math.nan, math.inf, -math.inf, 3.5, 1e300):
        vertices = [
            MissionItem(
                Command.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                Frame.GLOBAL,
                473970000 + 1000 * (k % 2),
                85450000 + 1000 * (k // 2),
                param1=count,
                mission_type=MissionType.FENCE,
            )
            for k in range(4)
        ]
        with pytest.raises(MissionError, match="fence item 0: a polygon of"):
            vehicle_mission([], vertices, [], flavour=Flavour.PX4)


def test_a_circle_of_nan_infinite_or_huge_radius_is_a_mission_error() -> None:
    import math

    import pytest

    from uav_planner.errors import MissionError

    for radius in (math.nan, math.inf, 1e300, 0.0, -5.0):
        circle = MissionItem(
            5004, Frame.GLOBAL, 473977420, 85455940, 0.0, param1=radius, mission_type=1
        )
        with pytest.raises(MissionError, match="a circle needs a radius in"):
            vehicle_mission([], [circle], [], flavour=Flavour.PX4)
