"""Every refusal from the vehicle comes back as a MavlinkError naming the result and the item.

ArduPilot keeps the items it took before the refusal (it stores them as they arrive). The vehicle
is on an in-memory link: no socket, no sleep, fake time.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from sitl_helpers import MakeMemorySim, held_as_sent, straight_route

from uav_planner.errors import MavlinkError, MavlinkResult
from uav_planner.items import fence_items
from uav_planner.mavlink.discovery import connect_link
from uav_planner.mavlink.wire import mavlink
from uav_planner.mission import Flavour, Mission, MissionItem

NACKS = [r for r in MavlinkResult if 0 < r < MavlinkResult.TIMEOUT]


@pytest.mark.parametrize("result", NACKS, ids=lambda r: r.name)
def test_every_nack_is_named(
    memory_sim: MakeMemorySim, sparse_mission: Mission, result: MavlinkResult
) -> None:
    # ArduPilot's INVALID_SEQUENCE does not end an upload (the client waits on), so a vehicle
    # that ends one with it is a PX4.
    wrong_seq = result is MavlinkResult.MAV_MISSION_INVALID_SEQUENCE
    flavour = Flavour.PX4 if wrong_seq else Flavour.ARDUPILOT
    sim, link = memory_sim(force_nack=(int(result), 3), flavour=flavour)
    items = straight_route(sparse_mission, 8, flavour)
    with connect_link(link, timeout_s=3) as vehicle, pytest.raises(MavlinkError) as e:
        vehicle.upload(items)
    assert e.value.result is result
    assert e.value.call == "upload(mission)"
    assert result.name in str(e.value) and "item 3 (" in str(e.value)
    assert e.value.stored == 3
    held = items[:3] if flavour is Flavour.ARDUPILOT else []
    assert held_as_sent(sim.items(0), held, flavour)


def test_refused_count_is_reported(memory_sim: MakeMemorySim, sparse_mission: Mission) -> None:
    _, link = memory_sim(force_nack=(int(MavlinkResult.MAV_MISSION_DENIED), -1))
    with connect_link(link, timeout_s=3) as vehicle, pytest.raises(MavlinkError) as e:
        vehicle.upload(straight_route(sparse_mission, 4, Flavour.ARDUPILOT))
    assert e.value.result is MavlinkResult.MAV_MISSION_DENIED
    assert "refused the count of 7 items" in str(e.value)


def _mission_with(items: list[MissionItem], k: int, **change: float | int) -> list[MissionItem]:
    out = list(items)
    out[k] = replace(out[k], **change)  # type: ignore[arg-type]
    return out


def test_real_refusals_and_the_old_mission_stays(
    memory_sim: MakeMemorySim, sparse_mission: Mission
) -> None:
    sim, link = memory_sim(capacity=(12, 8, 2))
    items = straight_route(sparse_mission, 5, Flavour.ARDUPILOT)
    fence = fence_items(sparse_mission)
    cases: list[tuple[list[MissionItem], MavlinkResult, str]] = [
        (
            straight_route(sparse_mission, 11, Flavour.ARDUPILOT),
            MavlinkResult.MAV_MISSION_NO_SPACE,
            "count of 14",
        ),
        (_mission_with(items, 2, frame=1), MavlinkResult.MAV_MISSION_UNSUPPORTED_FRAME, "item 2"),
        (_mission_with(items, 3, param2=-1.0), MavlinkResult.MAV_MISSION_INVALID_PARAM2, "item 3"),
        (
            _mission_with(items, 3, param1=math.nan),
            MavlinkResult.MAV_MISSION_INVALID_PARAM1,
            "item 3",
        ),
        (
            _mission_with(items, 2, x=950_000_000),
            MavlinkResult.MAV_MISSION_INVALID_PARAM5_X,
            "item 2",
        ),
        (
            _mission_with(items, 2, y=-1_850_000_000),
            MavlinkResult.MAV_MISSION_INVALID_PARAM6_Y,
            "item 2",
        ),
        (_mission_with(items, 4, z=math.inf), MavlinkResult.MAV_MISSION_INVALID_PARAM7, "item 4"),
        (_mission_with(items, 1, command=5001), MavlinkResult.MAV_MISSION_UNSUPPORTED, "item 1"),
        (  # ArduPilot validates a fence once its last item is in (AC_PolyFence_loader)
            [replace(f, param1=2.0) for f in fence[:2]],
            MavlinkResult.MAV_MISSION_ERROR,
            "item 1 (NAV_FENCE_POLYGON_VERTEX_INCLUSION) refused with MAV_MISSION_ERROR (the "
            "vehicle said: Invalid vertex count (2); Fence validation failed)",
        ),
    ]
    with connect_link(link, timeout_s=3) as vehicle:
        vehicle.upload(items)
        for bad, result, where in cases:
            with pytest.raises(MavlinkError) as e:
                vehicle.upload(bad)
            assert e.value.result is result, (result, e.value)
            assert result.name in str(e.value) and where in str(e.value)
        assert held_as_sent(sim.items(0), items, Flavour.ARDUPILOT)
        assert held_as_sent(vehicle.download(0), items, vehicle.flavour)


def test_out_of_range_item_gets_invalid_sequence(memory_sim: MakeMemorySim) -> None:
    _, link = memory_sim()
    link.send(mavlink.MAVLink_mission_count_message(1, 1, 2, 0))
    request = ["MISSION_REQUEST", "MISSION_REQUEST_INT"]  # ArduPilot asks with the first
    asked = link.recv(request, 1.0)
    assert asked is not None and asked.seq == 0
    link.send(
        mavlink.MAVLink_mission_item_int_message(
            1, 1, 5, 6, 16, 0, 1, 0, 0, 0, 0, 473977420, 85455940, 30, 0
        )
    )
    ack = link.recv(["MISSION_ACK"], 1.0)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_INVALID_SEQUENCE
