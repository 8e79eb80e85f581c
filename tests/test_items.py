"""Mission items of a mission (route, fence, rally), the MAVLink vocabulary, and command results."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from pymavlink.dialects.v20 import common as mavlink

from uav_planner.errors import ActionError, ActionResult, MissionError, OptionsError
from uav_planner.items import (
    RouteStyle,
    fence_items,
    home_item,
    rally_items,
    route_items,
    starts_with_takeoff,
    wire_items,
)
from uav_planner.mission import Entry, FinalAction, Flavour, GeoCircle, Mission, MissionItem
from uav_planner.vocabulary import (
    FENCE_COMMANDS,
    Autopilot,
    Command,
    Frame,
    MissionType,
    mission_type_name,
    position_scale,
)

HOME = (47.397742, 8.545594)


@pytest.fixture
def mission() -> Mission:
    fence = ((47.3970, 8.5440), (47.3970, 8.5470), (47.3990, 8.5470), (47.3990, 8.5440))
    zone = ((47.3978, 8.5450), (47.3978, 8.5455), (47.3982, 8.5455))
    return Mission(
        name="t",
        home=HOME,
        goal=(47.3985, 8.5465),
        altitude_m=25.0,
        fence=(fence,),
        no_fly=(zone,),
        no_fly_circles=(GeoCircle((47.3975, 8.5460), 12.5),),
        home_amsl_m=488.0,
        rally=((47.3972, 8.5442, 15.0),),
    )


def test_route_items_px4_and_ardupilot(mission: Mission) -> None:
    wp = [HOME, (47.3980, 8.5445), (47.3985, 8.5465)]
    px4 = route_items(wp, mission, style=RouteStyle(acceptance_radius_m=3.0, flavour=Flavour.PX4))
    assert [it.command for it in px4] == [22, 16, 16, 21]
    assert px4[1].x == 473980000 and px4[1].y == 85445000 and px4[1].param2 == 3.0
    assert all(it.z == 25.0 for it in px4[:3]) and px4[-1].z == 0.0
    ardu = route_items(
        wp, mission, style=RouteStyle(final_action=FinalAction.RTL, flavour=Flavour.ARDUPILOT)
    )
    assert ardu[0].frame == Frame.GLOBAL_INT and ardu[0].z == 488.0
    assert ardu[-1].command == Command.NAV_RETURN_TO_LAUNCH and len(ardu) == len(px4) + 1


def test_fence_and_rally_items(mission: Mission) -> None:
    fence = fence_items(mission)
    assert [it.command for it in fence] == [5001] * 4 + [5002] * 3 + [5004]
    assert [it.param1 for it in fence] == [4.0] * 4 + [3.0] * 3 + [12.5]
    assert all(it.mission_type == MissionType.FENCE for it in fence)
    (rally,) = rally_items(mission)
    assert (rally.command, rally.z, rally.mission_type) == (5100, 15.0, 2)


def test_position_scale() -> None:
    assert position_scale(Frame.GLOBAL_RELATIVE_ALT_INT) == 1e7
    assert position_scale(Frame.GLOBAL) == 1e7
    assert position_scale(1) == 1e4  # Frame.LOCAL_NED
    assert position_scale(Frame.MISSION) == 1.0


def test_home_item_is_ardupilot_item_0(mission: Mission) -> None:
    ardu = route_items([HOME, mission.goal], mission, style=RouteStyle(flavour=Flavour.ARDUPILOT))
    assert ardu[0] == home_item(mission)
    assert (ardu[0].command, ardu[0].frame, ardu[0].z) == (Command.NAV_WAYPOINT, 5, 488.0)


def test_enums_are_pymavlink_values() -> None:
    assert Frame.GLOBAL_RELATIVE_ALT_INT == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT == 6
    assert Command.NAV_RALLY_POINT == 5100 and MissionType.FENCE == 1 and MissionType.ALL == 255
    for enum, prefix in (
        (Frame, "MAV_FRAME_"),
        (Command, "MAV_CMD_"),
        (MissionType, "MAV_MISSION_TYPE_"),
        (Autopilot, "MAV_AUTOPILOT_"),
    ):
        for member in enum:
            assert getattr(mavlink, prefix + member.name) == member
    assert set(range(5000, 5005)) == FENCE_COMMANDS


def test_flavour_autopilot() -> None:
    for flavour in Flavour:
        assert Flavour.of_autopilot(flavour.autopilot) is flavour
    assert Flavour.of_autopilot(mavlink.MAV_AUTOPILOT_GENERIC) is Flavour.PX4


def test_mission_type_names() -> None:
    assert [mission_type_name(t) for t in MissionType] == ["mission", "fence", "rally", "all"]
    assert mission_type_name(7) == "7"


def test_action_error_names_call_and_result() -> None:
    e = ActionError(ActionResult.MAV_RESULT_DENIED, "arm()", "COMPONENT_ARM_DISARM refused")
    assert e.result is ActionResult.MAV_RESULT_DENIED and e.call == "arm()"
    assert str(e) == "arm() failed: MAV_RESULT_DENIED: COMPONENT_ARM_DISARM refused"
    for result in ActionResult:
        assert getattr(mavlink, result.name) == result


@pytest.mark.parametrize(
    "waypoint", [(math.inf, 8.5), (47.4, math.nan), (95.0, 8.5), (47.4, 181.0)]
)
def test_route_items_refuse_a_waypoint_that_is_no_position(
    mission: Mission, waypoint: tuple[float, float]
) -> None:
    # Found by benchmarks/fuzz_api.py: an infinite latitude was an OverflowError.
    with pytest.raises(MissionError, match=r"waypoint 1: .* is not a latitude and longitude"):
        route_items([HOME, waypoint], mission)
    with pytest.raises(OptionsError, match="acceptance radius"):
        RouteStyle(acceptance_radius_m=math.nan)
    with pytest.raises(OptionsError, match="speed"):
        RouteStyle(speed_m_s=-1.0)


def test_wire_items_give_each_flavour_its_own_forever(mission: Mission) -> None:
    """A jump that repeats forever: ArduPilot's -1, PX4's 65535 (its uint16 has no -1)."""
    wp = route_items([HOME, mission.goal], mission)[2]
    for forever in (-1.0, 65535.0):
        jump = MissionItem(Command.DO_JUMP, Frame.MISSION, param1=0.0, param2=forever)
        once = MissionItem(Command.DO_JUMP, Frame.MISSION, param1=0.0, param2=3.0)
        m = replace(mission, entries=(Entry(wp), Entry(jump), Entry(once)))
        ap, px4 = wire_items(m, Flavour.ARDUPILOT), wire_items(m, Flavour.PX4)
        assert [(it.param1, it.param2) for it in ap[2:]] == [(1.0, -1.0), (1.0, 3.0)]
        assert [(it.param1, it.param2) for it in px4[1:]] == [(0.0, 65535.0), (0.0, 3.0)]


def test_a_vtol_takeoff_after_a_delay_starts_an_ardupilot_mission(mission: Mission) -> None:
    """As AP_Mission::is_takeoff_next: TAKEOFF, TAKEOFF_LOCAL or VTOL_TAKEOFF; NAV_DELAY skipped."""
    home, takeoff, wp = route_items(
        [HOME, mission.goal], mission, style=RouteStyle(flavour=Flavour.ARDUPILOT)
    )[:3]
    delay = MissionItem(93, Frame.MISSION)
    vtol = MissionItem(84, takeoff.frame, takeoff.x, takeoff.y, takeoff.z)
    assert starts_with_takeoff([home, delay, vtol, wp])
    assert not starts_with_takeoff([home, wp, takeoff])
