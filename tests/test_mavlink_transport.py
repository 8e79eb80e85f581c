"""The in-memory link: messages cross as MAVLink 2 frames, waits are bounded in fake time."""

from __future__ import annotations

import pytest

from uav_planner.mavlink.transport import LATENCY_S, FakeClock, memory_pair
from uav_planner.mavlink.wire import mavlink


def test_a_message_crosses_with_its_ids_and_fields_after_the_latency() -> None:
    clock = FakeClock(10.0)
    gcs, vehicle = memory_pair((255, 190), (1, 1), clock)
    gcs.send(mavlink.MAVLink_mission_count_message(1, 1, 7, mavlink.MAV_MISSION_TYPE_FENCE))
    assert vehicle.recv(None, 0.0) is None  # not there yet
    msg = vehicle.recv(["MISSION_COUNT"], 1.0)
    assert msg is not None and (msg.count, msg.mission_type) == (7, 1)
    assert (msg.get_srcSystem(), msg.get_srcComponent()) == (255, 190)
    assert clock() == pytest.approx(10.0 + LATENCY_S)
    assert vehicle.source == (1, 1) and gcs.source == (255, 190)


def test_a_wait_runs_the_peer_and_ends_at_its_timeout_in_fake_time() -> None:
    clock = FakeClock()
    gcs, vehicle = memory_pair((255, 190), (1, 1), clock)
    turns: list[float] = []

    def peer() -> None:  # answers a heartbeat with a heartbeat, counting its turns
        turns.append(clock())
        if vehicle.recv(["HEARTBEAT"], 0.0) is not None:
            vehicle.send(mavlink.MAVLink_heartbeat_message(2, 3, 0, 0, 0, 3))

    gcs.idle = peer
    assert gcs.recv(["HEARTBEAT"], 0.5) is None  # nothing sent: the whole wait, no more
    assert clock() == pytest.approx(0.5) and len(turns) > 50
    gcs.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    answer = gcs.recv(["HEARTBEAT"], 0.5)
    assert answer is not None and answer.autopilot == 3
    assert clock() == pytest.approx(0.5 + 2 * LATENCY_S)


def test_other_types_are_dropped_and_a_closed_end_takes_nothing() -> None:
    gcs, vehicle = memory_pair((255, 190), (1, 1))
    gcs.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    gcs.send(mavlink.MAVLink_mission_clear_all_message(1, 1, 0))
    assert vehicle.recv(["MISSION_CLEAR_ALL"], 1.0) is not None
    assert vehicle.recv(None, 1.0) is None  # the heartbeat before it went with the wait
    gcs.send(mavlink.MAVLink_mission_clear_all_message(1, 1, 0))
    vehicle.close()
    assert vehicle.recv(None, 1.0) is None


def test_time_only_moves_on() -> None:
    with pytest.raises(ValueError, match="only moves on"):
        FakeClock().advance(-1.0)
