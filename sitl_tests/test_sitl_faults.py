"""A lossy, duplicating, reordering link: the upload completes and verifies.

A vehicle that falls silent times out within the bound, with a clear error; ArduPilot then holds
the items it took. These run on an in-memory link in fake time, so the bounds are exact; the
connection errors run on sockets.
"""

from __future__ import annotations

import re
import socket
import time

import pytest
from sitl_helpers import MakeMemorySim, held_as_sent, straight_route

from uav_planner.errors import MavlinkError, MavlinkResult
from uav_planner.mavlink.discovery import connect, connect_link
from uav_planner.mission import Flavour, Mission
from uav_planner.sim.faults import Faults


@pytest.mark.parametrize("seed", [1, 2])
def test_upload_under_20_percent_loss_and_duplicates(
    memory_sim: MakeMemorySim, sparse_mission: Mission, seed: int
) -> None:
    # With 11 tries a step fails only if ~11 round trips are lost (0.36**11 ≈ 1e-5 per step), so
    # both uploads must complete and verify; the failure paths have their own tests below.
    sim, link = memory_sim(faults=Faults(drop_in=0.2, drop_out=0.2, duplicate=0.1), seed=seed)
    old = straight_route(sparse_mission, 3, Flavour.ARDUPILOT)
    new = straight_route(sparse_mission, 27, Flavour.ARDUPILOT)
    with connect_link(link, timeout_s=3, step_timeout_s=0.25, retries=10) as vehicle:
        vehicle.upload(old)
        assert held_as_sent(sim.items(0), old, Flavour.ARDUPILOT)
        vehicle.upload(new)
    assert held_as_sent(sim.items(0), new, Flavour.ARDUPILOT)
    stats = sim.stats()
    assert stats.dropped_in > 0 and stats.dropped_out > 0 and stats.duplicated > 0


def test_upload_with_delay_and_reordering(
    memory_sim: MakeMemorySim, sparse_mission: Mission
) -> None:
    sim, link = memory_sim(
        faults=Faults(delay_s=0.005, reorder=0.2, reorder_delay_s=0.03, duplicate=0.2), seed=5
    )
    items = straight_route(sparse_mission, 30, Flavour.ARDUPILOT)
    with connect_link(link, timeout_s=3, step_timeout_s=0.5) as vehicle:
        vehicle.upload(items)
    assert held_as_sent(sim.items(0), items, Flavour.ARDUPILOT)


def test_vehicle_that_stops_answering_times_out(
    memory_sim: MakeMemorySim, sparse_mission: Mission
) -> None:
    sim, link = memory_sim()
    items = straight_route(sparse_mission, 10, Flavour.ARDUPILOT)
    with connect_link(link, timeout_s=3, step_timeout_s=0.1, retries=3) as vehicle:
        sim.silent = True
        start = link.clock()
        with pytest.raises(MavlinkError) as e:
            vehicle.upload(items)
        elapsed = link.clock() - start
    assert e.value.result is MavlinkResult.TIMEOUT
    assert "no request for item 0 after 4 tries of 0.1 s" in str(e.value)
    assert elapsed == pytest.approx(0.4, abs=0.01)  # 4 tries of 0.1 s, in the link's time


def test_vehicle_silent_mid_transfer_times_out_holding_what_it_took(
    memory_sim: MakeMemorySim, sparse_mission: Mission
) -> None:
    sim, link = memory_sim(force_nack=None)
    items = straight_route(sparse_mission, 40, Flavour.ARDUPILOT)
    with connect_link(link, timeout_s=3, step_timeout_s=0.4, retries=2) as vehicle:

        def go_silent(done: int, total: int) -> None:
            if done == 20:
                sim.silent = True

        with pytest.raises(MavlinkError) as e:
            vehicle.upload(items, progress=go_silent)
    # The vehicle may have asked for item 20 before it fell silent; it never answers after.
    assert e.value.result is MavlinkResult.TIMEOUT
    assert re.search(r"no request for item 2[01] after 3 tries", str(e.value)), e.value
    # It took at least the items it asked past, and perhaps the last one sent.
    k = e.value.stored
    assert k in (19, 20)
    held = sim.items(0)
    assert any(held_as_sent(held, items[:n], Flavour.ARDUPILOT) for n in (k, k + 1)), len(held)


def test_no_vehicle_gives_a_connect_timeout() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as quiet:
        quiet.bind(("127.0.0.1", 0))
        port = quiet.getsockname()[1]
        start = time.monotonic()
        with pytest.raises(MavlinkError) as e:
            connect(f"udpout:127.0.0.1:{port}", timeout_s=0.5)
    assert e.value.result is MavlinkResult.TIMEOUT and "no vehicle heartbeat in 0.5 s" in str(
        e.value
    )
    assert time.monotonic() - start < 1.5


def test_bad_address_is_a_connection_error() -> None:
    with pytest.raises(MavlinkError) as e:
        connect("tcp:127.0.0.1:1", timeout_s=0.5)
    assert e.value.result is MavlinkResult.CONNECTION_FAILED
