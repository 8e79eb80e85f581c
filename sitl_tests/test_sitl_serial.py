"""A serial link (a pty standing in for /dev/ttyACM0) with our own source ids."""

from __future__ import annotations

import os
import threading
import time
import tty

from uav_planner.mavlink.discovery import connect
from uav_planner.mavlink.wire import mavlink


def test_connect_over_a_serial_port_with_chosen_source_ids() -> None:
    master, slave = os.openpty()
    tty.setraw(slave)  # no echo of what the autopilot writes before the port is opened
    port = os.ttyname(slave)
    vehicle = mavlink.MAVLink(None, srcSystem=7, srcComponent=mavlink.MAV_COMP_ID_AUTOPILOT1)
    stop = threading.Event()
    heard: list[tuple[int, int]] = []

    def autopilot() -> None:
        parser = mavlink.MAVLink(None)
        parser.robust_parsing = True
        os.set_blocking(master, False)
        while not stop.is_set():
            beat = vehicle.heartbeat_encode(
                mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 0
            )
            try:
                os.write(master, beat.pack(vehicle))
                data = os.read(master, 4096)
            except BlockingIOError:
                data = b""
            for msg in parser.parse_buffer(data) or []:
                heard.append((msg.get_srcSystem(), msg.get_srcComponent()))
            time.sleep(0.05)

    thread = threading.Thread(target=autopilot, daemon=True)
    thread.start()
    try:
        with connect(
            f"serial://{port}:57600", timeout_s=5, source_system=42, source_component=191
        ) as link:
            assert link.target == (7, mavlink.MAV_COMP_ID_AUTOPILOT1)
            deadline = time.monotonic() + 2  # connect sent heartbeats while it listened
            while (42, 191) not in heard and time.monotonic() < deadline:
                time.sleep(0.05)
        assert (42, 191) in heard  # our heartbeat, with the ids we chose
    finally:
        stop.set()
        thread.join(2)
        os.close(master)
        os.close(slave)
