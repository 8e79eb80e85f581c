"""Mission items and the wire helpers (signing keys, conversion, comparison)."""

from __future__ import annotations

import hashlib
import math
from dataclasses import replace

import numpy as np
import pytest

from uav_planner.errors import MavlinkError, MavlinkResult
from uav_planner.mavlink import items as mi
from uav_planner.mavlink.items import FinalAction, Flavour, MissionItem
from uav_planner.mavlink.wire import (
    compare_items,
    item_differences,
    item_from_msg,
    mavlink,
    mission_result,
    result_name,
    signing_key,
)
from uav_planner.mission import GeoCircle, Mission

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
    px4 = mi.route_items(wp, mission, acceptance_radius_m=3.0)
    assert [it.command for it in px4] == [22, 16, 16, 21]
    assert px4[1].x == 473980000 and px4[1].y == 85445000 and px4[1].param2 == 3.0
    assert all(it.z == 25.0 for it in px4[:3]) and px4[-1].z == 0.0
    ardu = mi.route_items(wp, mission, flavour=Flavour.ARDUPILOT, final_action=FinalAction.RTL)
    assert ardu[0].frame == mi.MAV_FRAME_GLOBAL_INT and ardu[0].z == 488.0
    assert ardu[-1].command == mi.MAV_CMD_NAV_RETURN_TO_LAUNCH and len(ardu) == len(px4) + 1


def test_fence_and_rally_items(mission: Mission) -> None:
    fence = mi.fence_items(mission)
    assert [it.command for it in fence] == [5001] * 4 + [5002] * 3 + [5004]
    assert [it.param1 for it in fence] == [4.0] * 4 + [3.0] * 3 + [12.5]
    assert all(it.mission_type == mi.MISSION_TYPE_FENCE for it in fence)
    (rally,) = mi.rally_items(mission)
    assert (rally.command, rally.z, rally.mission_type) == (5100, 15.0, 2)


def test_position_scale() -> None:
    assert mi.position_scale(mi.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) == 1e7
    assert mi.position_scale(mi.MAV_FRAME_GLOBAL) == 1e7
    assert mi.position_scale(1) == 1e4  # MAV_FRAME_LOCAL_NED
    assert mi.position_scale(mi.MAV_FRAME_MISSION) == 1.0


def test_signing_key_hex_and_passphrase() -> None:
    hex_key = "00ff" * 16
    assert signing_key(hex_key) == bytes.fromhex(hex_key)
    assert signing_key("correct horse") == hashlib.sha256(b"correct horse").digest()
    assert len(signing_key("x")) == 32
    with pytest.raises(MavlinkError) as e:
        signing_key("")
    assert e.value.result is MavlinkResult.SIGNING


def test_item_from_float_and_int_messages() -> None:
    mav = mavlink.MAVLink(None)
    f = mav.mission_item_encode(
        1, 1, 0, 6, 16, 0, 1, 0, 2, 0, math.nan, 47.3977421, 8.5455942, 30, 0
    )
    i = mav.mission_item_int_encode(
        1, 1, 0, 6, 16, 0, 1, 0, 2, 0, math.nan, 473977421, 85455942, 30, 1
    )
    a, b = item_from_msg(f), item_from_msg(i)
    assert (a.x, a.y) == (473977421, 85455942)
    assert item_differences(a, replace(b, mission_type=0)) == []
    assert b.mission_type == 1 and math.isnan(b.param4)


def test_compare_items_tolerance_nan_and_mismatch() -> None:
    a = MissionItem(16, 6, 1, 2, 30.1, param4=math.nan)
    same = MissionItem(16, 6, 1, 2, float(np.float32(30.1)), param4=math.nan)
    compare_items([a], [same], "upload(mission)")
    with pytest.raises(MavlinkError) as e:
        compare_items([a], [replace(a, x=2)], "upload(mission)")
    assert e.value.result is MavlinkResult.VERIFY_MISMATCH and "item 0" in str(e.value)
    with pytest.raises(MavlinkError, match="uploaded 1 items but the vehicle holds 0"):
        compare_items([a], [], "upload(mission)")
    assert item_differences(a, replace(a, param4=0.0)) == ["param4 nan != 0.0"]


def test_mission_result_names() -> None:
    assert mission_result(4) is MavlinkResult.MAV_MISSION_NO_SPACE
    assert result_name(13) == "MAV_MISSION_INVALID_SEQUENCE"
    assert mission_result(99) is MavlinkResult.MAV_MISSION_ERROR
    assert result_name(99) == "MAV_MISSION_RESULT 99"
