"""The sim personalities follow ArduPilot's and PX4's sources: fence validation, storage, checks."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from uav_planner.autopilots import ARDUPILOT_SITL, PX4_SITL, Storage, fence_storage_bytes
from uav_planner.io import load_mission
from uav_planner.items import RouteStyle, fence_items, home_item, route_items
from uav_planner.mission import Flavour, MissionItem
from uav_planner.shipped import shipped_path
from uav_planner.sim.personalities import PX4, ArduPilot, PX4Params
from uav_planner.sim.vehicle import mavlink
from uav_planner.vocabulary import Command, Frame, MissionType

MISSION = load_mission(shipped_path("missions", "default.plan"))
HOME = (MISSION.home[0], MISSION.home[1], MISSION.home_amsl_m)
FENCE = MissionType.FENCE


def _vertex(command: int, n: float, k: int = 0) -> MissionItem:
    return MissionItem(
        command,
        Frame.GLOBAL,
        473977420 + 100 * k,
        85455940 + 37 * k,
        0.0,
        param1=n,
        mission_type=FENCE,
    )


def test_fence_storage_follows_ac_polyfence_loader() -> None:
    items = fence_items(MISSION)
    polygons, circles = (
        len(MISSION.fence) + len(MISSION.no_fly),
        len(MISSION.fence_circles) + len(MISSION.no_fly_circles),
    )
    vertices = sum(map(len, (*MISSION.fence, *MISSION.no_fly)))
    assert fence_storage_bytes(items) == 4 + 2 * polygons + 8 * vertices + 13 * circles == 582
    assert (
        ARDUPILOT_SITL.fence_room(items)
        == "68 fence items need 582 bytes of fence storage, more than its 560"
    )
    assert PX4_SITL.fence_room(items) == "68 fence items, more than the 64 it stores"
    assert Storage(100, 100, 10).fence_room(items) is None


@pytest.mark.parametrize(
    ("items", "text"),
    [
        ([_vertex(5001, 2.0, k) for k in range(2)], "Invalid vertex count (2)"),
        (
            [_vertex(5001, 3.0, 0), _vertex(5002, 3.0, 1), _vertex(5001, 3.0, 2)],
            "Received incorrect vertex type (want=98 got=97)",
        ),
        (
            [_vertex(5001, 3.0, 0), _vertex(5001, 4.0, 1), _vertex(5001, 3.0, 2)],
            "Unexpected vertex count want=3 got=4",
        ),
        (
            [_vertex(5001, 3.0, 0), _vertex(5004, 5.0, 1)],
            "Received incorrect type (want=98 got=93)",
        ),
        ([_vertex(5004, 0.0)], "Non-positive circle radius"),
        ([_vertex(5001, 3.0, k) for k in range(2)], "Incorrect item count"),
        ([_vertex(5000, 0.0), _vertex(5000, 0.0, 1)], "Multiple return points"),
    ],
)
def test_ardupilot_validates_a_fence_when_its_last_item_arrives(
    items: list[MissionItem], text: str
) -> None:
    ap = ArduPilot(HOME, ARDUPILOT_SITL)
    assert all(
        ap.check(it, FENCE) == mavlink.MAV_MISSION_ACCEPTED for it in items
    )  # one by one: fine
    done = ap.complete([ap.store(it, FENCE) for it in items], FENCE)
    assert done.result == mavlink.MAV_MISSION_ERROR
    assert done.texts == (text, "Fence validation failed")


def test_ardupilot_fence_storage_and_counts() -> None:
    ap = ArduPilot(HOME, ARDUPILOT_SITL)
    done = ap.complete(fence_items(MISSION), FENCE)
    assert (done.result, done.texts) == (mavlink.MAV_MISSION_ERROR, ("Fence exceeds storage size",))
    assert ap.capacity(FENCE) == 70 and ap.no_space(FENCE, 71) == ("Only 70 items are supported",)


def test_ardupilot_nan_rules_and_takeoff_gate() -> None:
    ap = ArduPilot(HOME, ARDUPILOT_SITL)
    wp = MissionItem(
        Command.NAV_WAYPOINT,
        Frame.GLOBAL_RELATIVE_ALT_INT,
        473977420,
        85455940,
        30.0,
        param4=math.nan,
    )
    assert ap.check(wp, 0) == mavlink.MAV_MISSION_ACCEPTED
    assert ap.check(replace(wp, param2=math.nan), 0) == mavlink.MAV_MISSION_INVALID_PARAM2
    loiter = replace(wp, command=Command.NAV_LOITER_UNLIM)
    assert ap.check(loiter, 0) == mavlink.MAV_MISSION_INVALID_PARAM4
    assert ap.check(replace(wp, frame=Frame.LOCAL_NED), 0) == mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    route = route_items(
        [MISSION.home, MISSION.goal], MISSION, style=RouteStyle(flavour=Flavour.ARDUPILOT)
    )
    assert ap.start_refusal(route, [], landed=True) is None
    no_takeoff = [home_item(MISSION), *route[2:]]
    assert ap.start_refusal(no_takeoff, [], landed=True) == (
        mavlink.MAV_RESULT_FAILED,
        "Auto: Missing Takeoff Cmd",
    )
    assert ap.start_refusal(no_takeoff, [], landed=False) is None  # airborne: AUTO is fine


def test_px4_feasibility_checks_name_their_failure() -> None:
    px4 = PX4(HOME, PX4_SITL)
    route = route_items(
        [MISSION.home, MISSION.goal], MISSION, style=RouteStyle(flavour=Flavour.PX4)
    )
    assert px4.feasibility(route, []) == ()
    ardupilot_layout = route_items(
        [MISSION.home, MISSION.goal], MISSION, style=RouteStyle(flavour=Flavour.ARDUPILOT)
    )
    assert px4.feasibility(ardupilot_layout, []) == (
        "Mission rejected: takeoff not first waypoint item",
    )
    low = [replace(route[0], z=2.5), *route[1:]]
    assert px4.feasibility(low, []) == ("Mission rejected: Takeoff altitude too low!",)
    near = PX4(HOME, PX4_SITL, PX4Params(mis_dist_1wp_m=1.0, mis_dist_wps_m=100.0))
    far = [route[0], replace(route[1], x=route[1].x + 20_000), *route[2:]]
    (text,) = near.feasibility(far, [])
    assert text.startswith("Distance between waypoints too far: ") and text.endswith(
        " meters, 100 max."
    )
    first_far = PX4(HOME, PX4_SITL, PX4Params(mis_dist_1wp_m=1.0))
    assert first_far.feasibility([replace(route[0], x=route[0].x + 200), *route[1:]], [])[
        0
    ].startswith("First waypoint too far away: 2m, 1 max")
    # The straight line home → goal has its waypoints outside no zone but the goal in the fence;
    # a waypoint in a zone is refused (legs are not checked, as in PX4).
    zone = MISSION.no_fly[0]
    inside = (sum(v[0] for v in zone) / len(zone), sum(v[1] for v in zone) / len(zone))
    bad = [
        *route[:-1],
        replace(route[1], x=round(inside[0] * 1e7), y=round(inside[1] * 1e7)),
        route[-1],
    ]
    assert px4.feasibility(bad, fence_items(MISSION)) == (
        f"Geofence violation for waypoint {len(bad) - 1}",
    )
    assert px4.start_refusal(bad, fence_items(MISSION), landed=True) == (
        mavlink.MAV_RESULT_DENIED,
        "Switching to Mission is currently not available",
    )


def _jump(target: int, repeats: float) -> MissionItem:
    return MissionItem(Command.DO_JUMP, Frame.MISSION, param1=float(target), param2=repeats)


def test_ardupilot_jumps_as_ap_mission_get_next_cmd() -> None:
    ap = ArduPilot(HOME, ARDUPILOT_SITL)
    wp = replace(home_item(MISSION), frame=Frame.GLOBAL_RELATIVE_ALT_INT, z=20.0)
    mission = [home_item(MISSION), wp, wp, _jump(1, 2.0), wp]
    runs: dict[int, int] = {}
    # Repeat count 2: jumps twice, then on past it.
    assert [ap.next_item(mission, 3, runs) for _ in range(3)] == [1, 1, 4]
    assert runs == {3: 2}
    for forever in (-1.0, 65535.0):  # an int16: 65535 wraps to -1, forever
        loop = [*mission[:3], _jump(1, forever), wp]
        assert all(ap.next_item(loop, 3, {}) == 1 for _ in range(5))
    assert ap.next_item([*mission[:3], _jump(0, 1.0), wp], 3, {}) is None  # home: it ends
    assert ap.next_item([*mission[:3], _jump(9, 1.0)], 3, {}) is None  # past the end
    # 64 jumps in a row are followed, the 65th ends the mission.
    for jumps, found in ((64, 65), (65, None)):
        chain = [home_item(MISSION), *(_jump(k + 2, -1.0) for k in range(jumps)), wp]
        assert ap.next_item(chain, 1, {}) == found
    # VTOL take-off and landing may carry NaN where ArduPilot allows it; infinity never.
    vtol = replace(wp, command=mavlink.MAV_CMD_NAV_VTOL_LAND, param3=math.nan, param4=math.nan)
    assert ap.check(vtol, 0) == mavlink.MAV_MISSION_ACCEPTED
    assert ap.check(replace(wp, param1=math.inf), 0) == mavlink.MAV_MISSION_INVALID_PARAM1
    takeoff = replace(wp, command=mavlink.MAV_CMD_NAV_VTOL_TAKEOFF, param4=math.nan)
    assert ap.start_refusal([home_item(MISSION), takeoff, wp], [], landed=True) is None


def test_px4_jumps_as_mission_base_get_non_jump_item() -> None:
    px4 = PX4(HOME, PX4_SITL)
    wp = replace(home_item(MISSION), frame=Frame.GLOBAL_RELATIVE_ALT_INT, z=20.0)
    runs: dict[int, int] = {}
    mission = [wp, wp, _jump(0, 1.0), wp]
    assert [px4.next_item(mission, 2, runs) for _ in range(2)] == [0, 3]
    # No "forever": a uint16, -1 reads as 65535 on SITL's x86-64.
    assert px4.jump_repeats(_jump(0, -1.0)) == 65535 == px4.jump_repeats(_jump(0, 65535.0))
    assert px4.next_item([wp, _jump(5, 1.0)], 1, {}) is None  # outside the mission: it ends
    # After 10 jumps in a row the item reached is made current, unread (here one more jump).
    chain = [*(_jump(k + 1, 1.0) for k in range(11)), wp]
    assert px4.next_item(chain, 0, {}) == 10
