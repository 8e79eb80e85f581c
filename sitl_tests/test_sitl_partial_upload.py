"""An upload that fails part-way: what each personality then holds, and what the user is told.

ArduPilot stores items as they arrive (``MissionItemProtocol_Waypoints``: the count cuts the list,
each item overwrites its place), so the vehicle keeps a mixed mission; PX4 fills its other storage
slot and switches only when the last item is in, so it keeps the old one whole. The protocol
cases run on an in-memory link in fake time (the vehicle's own upload timeout passes without a
sleep); the command line's report runs on a socket.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest
from sitl_helpers import MakeMemorySim, MakeSim, held_as_sent, straight_route

from uav_planner.cli import main
from uav_planner.errors import MavlinkError, MavlinkResult
from uav_planner.io.wpl import write_wpl
from uav_planner.items import fence_items
from uav_planner.mavlink.client import Vehicle
from uav_planner.mavlink.discovery import connect, connect_link
from uav_planner.mavlink.transport import FakeClock
from uav_planner.mavlink.upload import upload_sets
from uav_planner.mavlink.wire import mavlink
from uav_planner.mission import Flavour, Mission, MissionItem
from uav_planner.sim.faults import Faults
from uav_planner.sim.vehicle import SimVehicle
from uav_planner.vocabulary import MissionType

FLAVOURS = [Flavour.ARDUPILOT, Flavour.PX4]
BAD = 5
"""The item the vehicle refuses (a negative acceptance radius: INVALID_PARAM2 on both)."""
VEHICLE_TIMEOUT_S = 3.0
"""The simulated vehicle's upload timeout (ArduPilot's real one is 8 s, PX4's 5 s)."""
STEP_S = 0.5
"""The ground station's wait per step: it gives up a silent link after 2 tries (1 s), well before
the vehicle's timeout."""
MISSION = MissionType.MISSION


def _held_after(
    old: list[MissionItem], new: list[MissionItem], k: int, flavour: Flavour
) -> list[MissionItem]:
    """What the vehicle holds once it took ``k`` items of ``new`` over ``old``, then stopped."""
    if flavour is Flavour.PX4:
        return old
    return new[:k] + old[k : len(new)]  # cut to the new count, the first k overwritten


def _refused(vehicle: Vehicle, old: list[MissionItem], new: list[MissionItem]) -> None:
    """Item BAD of ``new`` is refused: the vehicle holds what its autopilot stored, and says so."""
    bad = list(new)
    bad[BAD] = replace(bad[BAD], param2=-1.0)
    with pytest.raises(MavlinkError) as e:
        upload_sets(vehicle, [(MISSION, bad)])
    assert e.value.result is MavlinkResult.MAV_MISSION_INVALID_PARAM2 and e.value.stored == BAD
    held = vehicle.download(MISSION)
    assert held_as_sent(held, _held_after(old, bad, BAD, vehicle.flavour), vehicle.flavour)
    if vehicle.flavour is Flavour.ARDUPILOT:
        assert not held_as_sent(held, old, vehicle.flavour)
        assert str(e.value).endswith(
            "refused with MAV_MISSION_INVALID_PARAM2; the vehicle's mission is now incomplete "
            "(ArduPilot stores items as they arrive): items 0-4 are from this upload and any "
            "after them are left from its previous mission; do not fly it: upload again, or "
            "clear it with MISSION_CLEAR_ALL (uav-planner clear)"
        ), e.value
    else:
        assert str(e.value).endswith(
            "refused with MAV_MISSION_INVALID_PARAM2; the mission was refused: the vehicle's "
            "previous mission is unchanged"
        ), e.value


def _link_lost(
    sim: SimVehicle,
    vehicle: Vehicle,
    clock: FakeClock,
    old: list[MissionItem],
    new: list[MissionItem],
) -> None:
    """The link goes quiet as item 6 is asked for; the ground station gives up and cancels."""

    def cut(done: int, total: int) -> None:
        sim.silent = sim.silent or done == 7

    with pytest.raises(MavlinkError) as e:
        upload_sets(vehicle, [(MISSION, new)], progress=cut)
    sim.silent = False
    given_up = clock()
    if vehicle.flavour is Flavour.ARDUPILOT:
        # It ignores the cancel and goes on receiving until its own timeout: no download yet.
        with pytest.raises(MavlinkError) as busy:
            vehicle.download(MISSION)
        assert busy.value.result is MavlinkResult.MAV_MISSION_DENIED
        clock.advance(max(0.0, VEHICLE_TIMEOUT_S + 0.1 - (clock() - given_up)))
    held = vehicle.download(MISSION)
    # Item 6 went out as the link went quiet: the vehicle may have taken it, and even asked for
    # item 7 (and then taken that) before it fell silent.
    k = e.value.stored
    assert e.value.result is MavlinkResult.TIMEOUT and k in (6, 7)
    assert any(
        held_as_sent(held, _held_after(old, new, j, vehicle.flavour), vehicle.flavour)
        for j in (k, k + 1)
    )
    if vehicle.flavour is Flavour.ARDUPILOT:
        assert (
            "the vehicle's mission is now incomplete (ArduPilot stores items as they arrive): "
            f"at least items 0-{k - 1} are from this upload and any after them are left from its "
            "previous mission; do not fly it: upload again, or clear it with MISSION_CLEAR_ALL (uav-planner clear) "
            "once the vehicle gives up the upload (8 s)"
        ) in str(e.value)
    else:
        assert str(e.value).endswith(
            "the mission upload was cancelled: the vehicle's previous mission is unchanged"
        )


@pytest.mark.parametrize("flavour", FLAVOURS, ids=lambda f: f.value)
def test_failed_uploads_then_a_download(
    memory_sim: MakeMemorySim, sparse_mission: Mission, flavour: Flavour
) -> None:
    clock = FakeClock()
    sim, link = memory_sim(clock, flavour=flavour, upload_timeout_s=VEHICLE_TIMEOUT_S)
    old = straight_route(sparse_mission, 10, flavour)
    new = straight_route(sparse_mission, 5, flavour)  # shorter: ArduPilot cuts the old one
    with connect_link(link, timeout_s=3, step_timeout_s=STEP_S, retries=1) as vehicle:
        vehicle.upload(old)
        _refused(vehicle, old, new)
        vehicle.upload(old)
        _link_lost(sim, vehicle, clock, old, straight_route(sparse_mission, 7, flavour))
        vehicle.upload(old)
        assert held_as_sent(sim.items(MISSION), old, flavour)


@pytest.mark.parametrize("flavour", FLAVOURS, ids=lambda f: f.value)
def test_a_refusal_from_the_cli_is_one_line_and_clear_clears(
    make_sim: MakeSim,
    sparse_mission: Mission,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    flavour: Flavour,
) -> None:
    sim = make_sim(flavour=flavour)
    old = straight_route(sparse_mission, 10, flavour)
    with connect(sim.client_url, timeout_s=3) as vehicle:
        vehicle.upload(old)
    # The same refusal from the command line: one line, exit code 1. A WPL file has ArduPilot's
    # layout (home at row 0); PX4 gets it without the home row.
    src = tmp_path / "new.waypoints"
    file_items = straight_route(sparse_mission, 5, Flavour.ARDUPILOT)
    file_items[BAD] = replace(file_items[BAD], param2=-1.0)
    write_wpl(src, file_items)
    argv = ["upload", str(src), "--connection", sim.client_url, "--timeout", "3"]
    assert main([*argv, "--target-system", "1", "--target-component", "1"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("uav-planner upload: error: upload(mission)")
    if flavour is Flavour.ARDUPILOT:
        assert "the vehicle's mission is now incomplete" in err and "items 0-4 are from" in err
        assert err.rstrip().endswith(
            "do not fly it: upload again, or clear it with MISSION_CLEAR_ALL (uav-planner clear)"
        )
        assert held_as_sent(sim.items(MISSION), _held_after(old, file_items, BAD, flavour), flavour)
    else:
        assert err.rstrip().endswith("the vehicle's previous mission is unchanged")
        assert held_as_sent(sim.items(MISSION), old, flavour)
    # What the line advises: clear the mission from the command line (the fence is left alone).
    fence = fence_items(sparse_mission)
    with connect(sim.client_url, timeout_s=3) as vehicle:
        vehicle.upload(fence, MissionType.FENCE)
    link = ["--connection", sim.client_url, "--timeout", "3"]
    assert main(["clear", *link]) == 0
    assert capsys.readouterr().out.startswith(f"cleared the mission of system 1 ({flavour.value})")
    assert sim.items(MISSION) == []
    assert len(sim.items(MissionType.FENCE)) == len(fence)
    assert main(["clear", "--type", "all", *link, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["cleared"] == ["mission", "fence", "rally"]
    assert sim.items(MissionType.FENCE) == []


@pytest.mark.parametrize("flavour", FLAVOURS, ids=lambda f: f.value)
def test_an_item_out_of_sequence_does_not_end_the_upload(
    memory_sim: MakeMemorySim, sparse_mission: Mission, flavour: Flavour
) -> None:
    # ArduPilot answers it with INVALID_SEQUENCE, PX4 ignores it; both go on receiving.
    sim, link = memory_sim(flavour=flavour)
    items = straight_route(sparse_mission, 1, flavour)[:3]
    requests = ["MISSION_REQUEST", "MISSION_REQUEST_INT"]
    acks: list[int] = []

    def send(seq: int) -> None:
        it = items[min(seq, 2)]
        p = (it.param1, it.param2, it.param3, it.param4)
        link.send(
            mavlink.MAVLink_mission_item_int_message(
                1, 1, seq, it.frame, it.command, 0, 1, *p, it.x, it.y, it.z, 0
            )
        )

    def listen(seconds: float) -> list[int]:
        """Requests (their seq) heard for ``seconds``; MISSION_ACKs go to ``acks``."""
        asked, end = [], link.clock() + seconds
        while (left := end - link.clock()) > 0:
            msg = link.recv([*requests, "MISSION_ACK"], left)
            if msg is not None and msg.get_type() == "MISSION_ACK":
                acks.append(int(msg.type))
            elif msg is not None:
                asked.append(int(msg.seq))
        return asked

    def asked_for() -> int | None:
        msg = link.recv(requests, 1.0)
        return None if msg is None else int(msg.seq)

    link.send(mavlink.MAVLink_mission_count_message(1, 1, 3, 0))
    assert asked_for() == 0
    send(0)
    assert asked_for() == 1
    send(0)  # a repeat
    send(7)  # past the end
    listen(0.15)
    send(1)
    assert 2 in listen(0.15)
    send(2)
    listen(0.15)
    wrong_seq = mavlink.MAV_MISSION_INVALID_SEQUENCE
    if flavour is Flavour.ARDUPILOT:
        assert acks == [wrong_seq, wrong_seq, mavlink.MAV_MISSION_ACCEPTED]
    else:
        assert acks == [mavlink.MAV_MISSION_ACCEPTED]
    assert held_as_sent(sim.items(MISSION), items, flavour)


def test_ardupilot_answers_every_duplicate_and_the_upload_still_verifies(
    memory_sim: MakeMemorySim, sparse_mission: Mission
) -> None:
    sim, link = memory_sim(faults=Faults(duplicate=1.0), seed=3)
    items = straight_route(sparse_mission, 12, Flavour.ARDUPILOT)
    with connect_link(link, timeout_s=3, step_timeout_s=0.2) as vehicle:
        vehicle.upload(items)
    assert held_as_sent(sim.items(MISSION), items, Flavour.ARDUPILOT)
    assert sim.stats().duplicated > 2 * len(items)
