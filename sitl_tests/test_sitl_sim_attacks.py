"""Hostile ground stations against the simulated vehicle; after each attack an upload succeeds.

No message content stops it, spoofed source addresses do not make it send to every address ever
seen, and concurrent ground stations each complete their upload.
"""

from __future__ import annotations

import math
import socket
import threading
import time
from collections.abc import Iterator
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from sitl_helpers import MakeSim, held_as_sent, straight_route

from uav_planner.errors import MavlinkError
from uav_planner.items import fence_items
from uav_planner.mavlink.discovery import connect
from uav_planner.mavlink.wire import mavlink, open_link
from uav_planner.mission import Flavour, Mission
from uav_planner.sim.vehicle import SimVehicle
from uav_planner.vocabulary import Command, MissionType

_NASTY_FLOATS = (math.nan, math.inf, -math.inf, 3.4e38, -3.4e38, -1.0, 0.5, 2.0**31, 1e-45)


@pytest.fixture
def raw_link(make_sim: MakeSim) -> Iterator[tuple[SimVehicle, Any]]:
    sim = make_sim(accept_float_items=True, answer_float_requests=True)
    link = open_link(sim.client_url, source_system=77, source_component=190)
    yield sim, link
    link.close()


def _upload_works(sim: SimVehicle, mission: Mission) -> None:
    items = straight_route(mission, 5, Flavour.ARDUPILOT)
    with connect(sim.client_url, timeout_s=3, step_timeout_s=0.3) as vehicle:
        vehicle.upload(items)
    assert held_as_sent(sim.items(0), items, sim.config.flavour)


def _drain(sim: SimVehicle, link: Any, wait_s: float = 0.3) -> None:
    """Let the vehicle work through what was sent (bounded)."""
    end = time.monotonic() + wait_s
    while time.monotonic() < end:
        link.recv_match(blocking=True, timeout=0.02)


def test_nan_command_parameter_does_not_stop_the_vehicle(
    raw_link: tuple[SimVehicle, Any], sparse_mission: Mission
) -> None:
    sim, link = raw_link
    mav = link.mav
    mav.command_long_send(1, 1, Command.DO_SET_MISSION_CURRENT, 0, math.nan, 0, 0, 0, 0, 0, 0)
    ack = link.recv_match(type="COMMAND_ACK", blocking=True, timeout=2)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_DENIED
    assert sim._thread is not None and sim._thread.is_alive()
    _upload_works(sim, sparse_mission)


def test_seeded_hostile_messages_do_not_stop_the_vehicle(
    raw_link: tuple[SimVehicle, Any], sparse_mission: Mission
) -> None:
    sim, link = raw_link
    mav = link.mav
    rng = np.random.default_rng(15)

    def f() -> float:
        return float(_NASTY_FLOATS[rng.integers(len(_NASTY_FLOATS))])

    commands = [*Command, 0, 65535]
    for i in range(300):
        kind = i % 6
        if kind == 0:
            cmd = int(commands[rng.integers(len(commands))])
            mav.command_long_send(1, 1, cmd, 0, f(), f(), f(), f(), f(), f(), f())
        elif kind == 1:
            mav.mission_count_send(1, 1, int(rng.integers(0, 65536)), int(rng.integers(0, 256)))
        elif kind == 2:
            mav.mission_count_send(1, 1, 3, 0)
            send = mav.mission_item_send if rng.random() < 0.5 else mav.mission_item_int_send
            xy = (f(), f()) if send == mav.mission_item_send else (0, 0)
            send(1, 1, 0, 3, 16, 0, 1, f(), f(), f(), f(), *xy, f(), 0)
        elif kind == 3:
            mav.mission_request_int_send(1, 1, int(rng.integers(0, 65536)), int(rng.integers(256)))
            mav.mission_request_send(1, 1, int(rng.integers(0, 65536)), int(rng.integers(256)))
        elif kind == 4:
            mav.mission_set_current_send(1, 1, int(rng.integers(0, 65536)))
            mav.mission_clear_all_send(1, 1, int(rng.integers(256)))
        else:  # garbage bytes, and a frame cut short
            link.write(rng.bytes(int(rng.integers(1, 300))))
            link.write(bytes([0xFD, 200, 0, 0, 1, 77, 190, 76, 0, 0]))
        if i % 50 == 49:
            _drain(sim, link, 0.1)
    _drain(sim, link)
    assert sim._thread is not None and sim._thread.is_alive()
    _upload_works(sim, sparse_mission)


def test_spoofed_addresses_are_not_all_answered(make_sim: MakeSim, sparse_mission: Mission) -> None:
    # Every socket is one more source address; pymavlink's udpin would send to all of them.
    sim = make_sim()  # answers at most 64 addresses
    host, port = sim.client_url.split(":")[1:]
    heartbeat = open_link(sim.client_url, source_system=66, source_component=1)
    heartbeat.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, 8, 0, 0, 0)
    packet = bytes(
        heartbeat.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, 8, 0, 0, 0).pack(heartbeat.mav)
    )
    heartbeat.close()
    spoofers = []
    try:
        for _ in range(100):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", 0))
            s.setblocking(False)
            s.sendto(packet, (host, int(port)))
            spoofers.append(s)
        time.sleep(1.3)  # at least one vehicle heartbeat after the burst
        for s in spoofers:  # forget what came before the heartbeat's second
            while True:
                try:
                    s.recv(4096)
                except BlockingIOError:
                    break
        time.sleep(1.2)
        answered = 0
        for s in spoofers:
            try:
                s.recv(4096)
                answered += 1
            except BlockingIOError:
                pass
    finally:
        for s in spoofers:
            s.close()
    assert answered <= 64 and sim.stats().peers <= 64
    _upload_works(sim, sparse_mission)


def test_concurrent_ground_stations_each_complete(
    make_sim: MakeSim, sparse_mission: Mission
) -> None:
    sim = make_sim()
    items = straight_route(sparse_mission, 6, Flavour.ARDUPILOT)
    results: dict[int, str] = {}

    def upload(system: int) -> None:
        try:
            with connect(sim.client_url, timeout_s=5, step_timeout_s=0.5, retries=8) as vehicle:
                vehicle.link.mav.srcSystem = system  # type: ignore[attr-defined]  # a ground station of its own
                vehicle.upload(items, verify=False)
            results[system] = "ok"
        except Exception as e:  # each failure is reported by the assert below
            results[system] = str(e)

    threads = [threading.Thread(target=upload, args=(200 + i,)) for i in range(20)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert results == dict.fromkeys(range(200, 220), "ok")
    assert sim.stats().uploads == 20 and held_as_sent(sim.items(0), items, sim.config.flavour)


def test_a_full_session_table_answers_busy(make_sim: MakeSim, sparse_mission: Mission) -> None:
    sim = make_sim(max_sessions=2)
    link = open_link(sim.client_url, source_system=90, source_component=190)
    try:
        for system in (90, 91, 92):
            link.mav.srcSystem = system
            link.mav.mission_count_send(1, 1, 4, 0)
        ack = link.recv_match(type="MISSION_ACK", blocking=True, timeout=2)
    finally:
        link.close()
    assert ack is not None and ack.type == mavlink.MAV_MISSION_DENIED and ack.target_system == 92


def test_px4_refuses_a_fence_whose_vertex_count_disagrees_and_keeps_serving(
    make_sim: MakeSim, sparse_mission: Mission
) -> None:
    sim = make_sim(flavour=Flavour.PX4)
    fence = fence_items(sparse_mission)
    polygon = next(k for k, it in enumerate(fence) if it.command in (5001, 5002))
    n = int(fence[polygon].param1)
    # The first vertex says one more vertex than the polygon has: the run eats the next item.
    bad = [replace(it, param1=n + 1) if k == polygon else it for k, it in enumerate(fence)]
    mission = straight_route(sparse_mission, 5, Flavour.PX4)
    with connect(sim.client_url, timeout_s=3, step_timeout_s=0.3) as vehicle:
        vehicle.upload(mission)  # the fence checks run against a stored mission
        with pytest.raises(MavlinkError, match=r"MAV_MISSION_ERROR.*Geofence: fence item 0: bad"):
            vehicle.upload(bad, verify=False)
        infinite = [
            replace(it, param1=math.inf) if k == polygon else it for k, it in enumerate(fence)
        ]
        with pytest.raises(MavlinkError, match=r"MAV_MISSION_ERROR.*Geofence: fence item 0: bad"):
            vehicle.upload(infinite, verify=False)
        assert sim._thread is not None and sim._thread.is_alive()
        assert sim.items(MissionType.FENCE) == []  # the refused fence is not stored
        vehicle.upload(fence)
    assert held_as_sent(sim.items(MissionType.FENCE), fence, Flavour.PX4)
    _upload_works(sim, sparse_mission)
