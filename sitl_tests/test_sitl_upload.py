"""Upload, read back, clear: missions, geofences and rally points.

The protocol cases run on an in-memory link in fake time; the geofence and rally points go over
TCP, so that a socket link is tested too.
"""

from __future__ import annotations

from dataclasses import replace

import pytest
from sitl_helpers import MakeMemorySim, MakeSim, held_as_sent, straight_route

from uav_planner.errors import ActionError, ActionResult
from uav_planner.items import fence_items, rally_items
from uav_planner.mavlink.discovery import connect, connect_link
from uav_planner.mavlink.wire import mavlink
from uav_planner.mission import Flavour, Mission
from uav_planner.vocabulary import Command, MissionType


@pytest.mark.parametrize("flavour", [Flavour.ARDUPILOT, Flavour.PX4])
def test_100_item_mission_uploads_and_verifies(
    memory_sim: MakeMemorySim, sparse_mission: Mission, flavour: Flavour
) -> None:
    sim, link = memory_sim(flavour=flavour)
    with connect_link(link, timeout_s=3) as vehicle:
        assert vehicle.flavour is flavour and vehicle.target == (1, 1)
        items = straight_route(sparse_mission, 100 - 2 - (flavour is Flavour.ARDUPILOT), flavour)
        assert len(items) == 100
        seen: list[tuple[int, int]] = []
        vehicle.upload(items, progress=lambda done, total: seen.append((done, total)))
        assert held_as_sent(sim.items(0), items, sim.config.flavour)
        assert seen[-1] == (100, 100) and len(seen) == 100
        assert held_as_sent(vehicle.download(0), items, vehicle.flavour)


def test_fence_and_rally_points(make_sim: MakeSim, sparse_mission: Mission) -> None:
    sim = make_sim(listen="tcpin:127.0.0.1:0")
    mission = replace(
        sparse_mission,
        rally=(
            (sparse_mission.home[0] + 1e-4, sparse_mission.home[1], 20.0),
            (sparse_mission.goal[0], sparse_mission.goal[1], 25.0),
        ),
    )
    fence, rally = fence_items(mission), rally_items(mission)
    assert len(fence) > 10 and len(rally) == 2
    with connect(sim.client_url, timeout_s=3) as vehicle:
        vehicle.upload(fence)
        vehicle.upload(rally)
        assert held_as_sent(sim.items(MissionType.FENCE), fence, sim.config.flavour)
        assert held_as_sent(sim.items(MissionType.RALLY), rally, sim.config.flavour)
        assert sim.items(MissionType.MISSION) == []


def test_clear_and_empty_upload_use_clear_all(
    memory_sim: MakeMemorySim, sparse_mission: Mission
) -> None:
    sim, link = memory_sim()
    with connect_link(link, timeout_s=3) as vehicle:
        items = straight_route(sparse_mission, 5, vehicle.flavour)
        vehicle.upload(items)
        vehicle.clear(0)
        assert sim.items(0) == [] and vehicle.download(0) == []
        vehicle.upload(fence_items(sparse_mission))
        vehicle.upload([], MissionType.FENCE)  # clears with MISSION_CLEAR_ALL, then verifies
        assert sim.items(MissionType.FENCE) == []


def test_deprecated_mission_request_is_answered(
    memory_sim: MakeMemorySim, sparse_mission: Mission
) -> None:
    sim, link = memory_sim(legacy_requests=True)
    with connect_link(link, timeout_s=3) as vehicle:
        items = straight_route(sparse_mission, 20, vehicle.flavour)
        vehicle.upload(items)
        assert held_as_sent(sim.items(0), items, sim.config.flavour)


def test_vehicle_that_ignores_float_items_still_works(
    memory_sim: MakeMemorySim, sparse_mission: Mission
) -> None:
    """The client uses the _INT messages throughout.

    Real vehicles drop float MISSION_ITEM uploads silently and answer only MISSION_REQUEST_INT.
    """
    sim, link = memory_sim(accept_float_items=False, answer_float_requests=False)
    items = straight_route(sparse_mission, 10, Flavour.ARDUPILOT)
    # A float item is ignored: no ACK, nothing stored.
    link.send(mavlink.MAVLink_mission_count_message(1, 1, 1, 0))
    asked = link.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT"], 1.0)
    assert asked is not None and asked.seq == 0
    link.send(
        mavlink.MAVLink_mission_item_message(1, 1, 0, 6, 16, 0, 1, 0, 0, 0, 0, 47.4, 8.5, 30, 0)
    )
    assert link.recv(["MISSION_ACK"], 0.3) is None
    link.send(mavlink.MAVLink_mission_request_message(1, 1, 0, 0))  # unanswered either
    assert link.recv(["MISSION_ITEM"], 0.3) is None
    assert sim.items(0) == []
    # Finish the upload: until then (or its 8 s timeout) ArduPilot refuses other transfers.
    link.send(
        mavlink.MAVLink_mission_item_int_message(
            1, 1, 0, 6, 16, 0, 1, 0, 0, 0, 0, 474000000, 85000000, 30, 0
        )
    )
    ack = link.recv(["MISSION_ACK"], 1.0)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED
    with connect_link(link, timeout_s=3) as vehicle:
        vehicle.upload(items)
    assert held_as_sent(sim.items(0), items, sim.config.flavour)


def test_mission_current_and_set_current(
    memory_sim: MakeMemorySim, sparse_mission: Mission
) -> None:
    _, link = memory_sim()
    with connect_link(link, timeout_s=3) as vehicle:
        vehicle.upload(straight_route(sparse_mission, 6, vehicle.flavour))
        vehicle.set_current(4)
        deadline = link.clock() + 3
        seq = None
        while link.clock() < deadline and seq != 4:
            msg = vehicle.link.recv(["MISSION_CURRENT"], 0.5)
            seq = None if msg is None else msg.seq
        assert seq == 4 and msg is not None and msg.total == 9
        with pytest.raises(ActionError) as e:
            vehicle.set_current(99)
        assert e.value.result is ActionResult.MAV_RESULT_DENIED
        assert str(e.value).startswith("set_current(99) failed: MAV_RESULT_DENIED")


def test_mission_start_needs_arming(memory_sim: MakeMemorySim, sparse_mission: Mission) -> None:
    sim, link = memory_sim()
    with connect_link(link, timeout_s=3) as vehicle:
        vehicle.upload(straight_route(sparse_mission, 3, vehicle.flavour))
        with pytest.raises(ActionError) as e:
            vehicle.start_mission()
        assert e.value.result is ActionResult.MAV_RESULT_DENIED
        assert str(e.value) == "start_mission() failed: MAV_RESULT_DENIED: MISSION_START refused"
        assert not sim.armed
        vehicle.command(Command.COMPONENT_ARM_DISARM, 1.0)
        assert sim.armed


def test_unsupported_command_is_an_action_error(memory_sim: MakeMemorySim) -> None:
    _, link = memory_sim()
    with connect_link(link, timeout_s=3) as vehicle, pytest.raises(ActionError) as e:
        vehicle.command(mavlink.MAV_CMD_DO_SET_HOME, 1.0)
    assert e.value.result is ActionResult.MAV_RESULT_UNSUPPORTED
    assert e.value.call == "command(DO_SET_HOME)" and "DO_SET_HOME refused" in str(e.value)
