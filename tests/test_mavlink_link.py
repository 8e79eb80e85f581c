"""Links: a listening UDP port belongs to one socket, so parallel tests never share a vehicle."""

from __future__ import annotations

import os
import socket
import subprocess
import sys

import pytest

from uav_planner.errors import MavlinkError, MavlinkResult
from uav_planner.mavlink.links import parse_link_url
from uav_planner.mavlink.wire import open_link


def _reusable_socket() -> socket.socket:
    # What pymavlink's own udpin does: SO_REUSEADDR, with which Linux shares UDP ports.
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    s.bind(("127.0.0.1", 0))
    return s


def test_a_taken_port_is_refused() -> None:
    with _reusable_socket() as other:
        port = other.getsockname()[1]
        with pytest.raises(MavlinkError) as e:
            open_link(f"udpin:127.0.0.1:{port}", source_system=1, source_component=1)
    assert e.value.result is MavlinkResult.CONNECTION_FAILED


def test_port_zero_never_lands_on_a_used_port() -> None:
    held = [_reusable_socket() for _ in range(200)]
    links = [
        open_link("udpin:127.0.0.1:0", source_system=1, source_component=1) for _ in range(100)
    ]
    try:
        used = {s.getsockname()[1] for s in held}
        ports = [link.port.getsockname()[1] for link in links]
        assert len(set(ports)) == len(ports) and not used & set(ports)
    finally:
        for s in held:
            s.close()
        for link in links:
            link.close()


def test_udpin_link_still_talks() -> None:
    server = open_link("udpin:127.0.0.1:0", source_system=1, source_component=1)
    port = server.port.getsockname()[1]
    client = open_link(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
    try:
        client.mav.heartbeat_send(6, 8, 0, 0, 0)
        assert server.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0) is not None
        server.mav.heartbeat_send(2, 3, 0, 0, 0)
        assert client.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0).autopilot == 3
    finally:
        server.close()
        client.close()


@pytest.mark.parametrize(
    ("url", "device", "baud"),
    [
        ("udpin:127.0.0.1:0", "udpin:127.0.0.1:0", 115200),
        ("udpout:127.0.0.1:14550", "udpout:127.0.0.1:14550", 115200),
        ("tcp:127.0.0.1:5760", "tcp:127.0.0.1:5760", 115200),
        ("/dev/ttyACM0", "/dev/ttyACM0", 115200),
        ("/dev/ttyACM0,57600", "/dev/ttyACM0", 57600),
    ],
)
def test_link_urls_split_into_device_and_baud(url: str, device: str, baud: int) -> None:
    assert parse_link_url(url) == (device, baud)


@pytest.mark.parametrize(
    ("url", "message"),
    [
        ("udpout:127.0.0.1", "expected udpout:HOST:PORT"),
        ("tcp::5760", "expected tcp:HOST:PORT"),
        ("udpin:127.0.0.1:65536", "port 65536 is outside [0, 65535]"),
        ("tcp:127.0.0.1:0", "port 0 is outside [1, 65535]"),
        ("/dev/ttyACM0,0", "bad baud rate '0'"),
    ],
)
def test_malformed_link_urls_are_refused_before_opening(url: str, message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("[", r"\[")):
        parse_link_url(url)
    with pytest.raises(MavlinkError, match="CONNECTION_FAILED"):
        open_link(url, source_system=1, source_component=1)


_MAVLINK1_FIRST = """
import os
os.environ.pop("MAVLINK20", None)
from pymavlink import mavutil
before = mavutil.mavlink.WIRE_PROTOCOL_VERSION
from uav_planner.items import fence_items
from uav_planner.mavlink.discovery import connect
from uav_planner.shipped import shipped_path
from uav_planner.io import load_mission
from uav_planner.sim.vehicle import SimVehicle
from uav_planner.vocabulary import MissionType
fence = fence_items(load_mission(shipped_path("missions", "bench", "sparse_1.json")))
with SimVehicle() as sim, connect(sim.client_url, timeout_s=5) as vehicle:
    vehicle.upload(fence, MissionType.FENCE)
    held = len(sim.items(MissionType.FENCE))
print(before, mavutil.mavlink.WIRE_PROTOCOL_VERSION, os.environ.get("MAVLINK20"), held, len(fence))
"""


def test_the_package_leaves_pymavlinks_dialect_as_it_was_and_speaks_mavlink_2() -> None:
    # pymavlink imported first, as MAVLink 1; the fence's mission_type (a MAVLink 2 field) still
    # reaches the vehicle, which stores it as a fence.
    env = {k: v for k, v in os.environ.items() if k != "MAVLINK20"}
    run = subprocess.run(
        [sys.executable, "-c", _MAVLINK1_FIRST], capture_output=True, text=True, env=env, timeout=60
    )
    assert run.returncode == 0, run.stderr
    before, after, variable, held, sent = run.stdout.split()
    assert (before, after, variable) == ("1.0", "1.0", "None")
    assert held == sent and int(held) > 0
