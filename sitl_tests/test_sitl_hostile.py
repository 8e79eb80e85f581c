"""Hostile vehicles: every upload and download ends in time, with a typed error.

Whatever the peer sends, upload and download end within their overall timeout with a typed error
naming what the peer did, and a normal upload goes through afterwards.

Each test runs under an alarm, so that a client that hangs fails the test instead of stalling the
suite.
"""

from __future__ import annotations

import json
import re
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from hostile_peers import HostilePeer
from sitl_helpers import same_items, straight_route
from time_limit import time_limit

from uav_planner.cli import main
from uav_planner.errors import MavlinkError, MavlinkResult
from uav_planner.io.wpl import write_wpl
from uav_planner.items import fence_items, rally_items
from uav_planner.mavlink.client import transfer_deadline_s
from uav_planner.mavlink.discovery import HEARTBEAT_WINDOW_S, connect
from uav_planner.mavlink.upload import upload_sets
from uav_planner.mission import Flavour, Mission
from uav_planner.vocabulary import MissionType

BOUND_S = 20.0
"""No test here may run longer, seconds."""
STEP_S, RETRIES, TIMEOUT_S = 0.5, 3, 5.0
"""The settings of the issue's runs: ``--timeout 5 --step-timeout 0.5 --retries 3``."""
SLACK_S = 1.5
"""Room over a bound for a loaded machine, seconds."""


@pytest.fixture(autouse=True)
def bounded() -> Iterator[None]:
    """Fail a test that runs past :data:`BOUND_S`."""
    with time_limit(BOUND_S):
        yield


def _upload(peer: HostilePeer, mission: Mission) -> tuple[MavlinkError, float]:
    """Upload 10 waypoints to ``peer`` with the issue's settings; the error and its seconds.

    The seconds are those of the upload, not of the connect.
    """
    items = straight_route(mission, 10, Flavour.ARDUPILOT)
    with connect(peer.url, timeout_s=3, step_timeout_s=STEP_S, retries=RETRIES) as vehicle:
        start = time.monotonic()
        with pytest.raises(MavlinkError) as e:
            vehicle.upload(items, timeout_s=TIMEOUT_S)
        return e.value, time.monotonic() - start


def _upload_succeeds(peer: HostilePeer, mission: Mission) -> None:
    peer.kind = "honest"
    items = straight_route(mission, 10, Flavour.ARDUPILOT)
    with connect(peer.url, timeout_s=3, step_timeout_s=STEP_S, retries=RETRIES) as vehicle:
        vehicle.upload(items, timeout_s=TIMEOUT_S)
    assert same_items(peer.stored[MissionType.MISSION], items)


@pytest.mark.parametrize(
    ("kind", "what"),
    [
        ("past_end", r"asked 13 times for items past the end \(item 1[345] of 13"),
        ("ack_flood", "sent 13 accepting MISSION_ACKs before asking for item 0 of 13"),
        ("same_item", "asked for item 0 13 times without asking for item 1"),
        ("cycle", "went back over items 0 to 12 with 13 requests without sending its MISSION_ACK"),
    ],
)
def test_a_peer_that_talks_without_progress_is_named(
    sparse_mission: Mission, kind: str, what: str
) -> None:
    with HostilePeer(kind) as peer:
        error, took = _upload(peer, sparse_mission)
        assert error.result is MavlinkResult.PROTOCOL, error
        assert error.call == "upload(mission)"
        assert re.search(what, str(error)), error
        # The repeat limit (3 × (retries + 1) = 12) is reached long before any timer runs out.
        assert took < (RETRIES + 1) * STEP_S + SLACK_S
        _upload_succeeds(peer, sparse_mission)


def test_garbage_on_the_link_ends_by_the_overall_timeout(sparse_mission: Mission) -> None:
    # Two answers in three are swallowed by a partial frame, so each step needs about two
    # tries: it would go on for 15 s; and a forged signed heartbeat came first.
    with HostilePeer("garbage", seed=3) as peer:
        error, took = _upload(peer, sparse_mission)
        assert error.result is MavlinkResult.TIMEOUT, error
        assert "overall deadline passed" in str(error)
        assert "signs its messages" not in str(error)
        assert TIMEOUT_S - 0.1 < took < TIMEOUT_S + SLACK_S
        _upload_succeeds(peer, sparse_mission)


def test_cli_timeout_bounds_the_whole_upload(
    sparse_mission: Mission, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "route.waypoints"
    write_wpl(src, straight_route(sparse_mission, 10, Flavour.ARDUPILOT))
    argv = ["upload", str(src), "--timeout", "5", "--step-timeout", "0.5", "--retries", "3"]
    for kind in ("garbage", "same_item"):
        with HostilePeer(kind, seed=3) as peer:
            start = time.monotonic()
            assert main([*argv, "--connection", peer.url]) == 1
            took = time.monotonic() - start
        err = capsys.readouterr().err
        assert took < TIMEOUT_S + SLACK_S, (kind, took, err)
        assert err.count("\n") == 1 and "upload(mission) failed" in err
        assert "signs its messages" not in err


def test_download_from_a_silent_peer_ends_by_its_deadline(sparse_mission: Mission) -> None:
    # This peer never answers MISSION_REQUEST_LIST for a fence: the count step uses its retries.
    with HostilePeer("fence_refuser") as peer:
        peer.stored.pop(MissionType.FENCE)
        with connect(peer.url, timeout_s=3, step_timeout_s=0.2, retries=RETRIES) as vehicle:
            start = time.monotonic()
            with pytest.raises(MavlinkError) as e:
                vehicle.download(MissionType.FENCE, timeout_s=0.5)
            took = time.monotonic() - start
    assert e.value.result is MavlinkResult.TIMEOUT
    assert "overall deadline passed" in str(e.value) and took < 0.5 + SLACK_S


def test_many_fake_systems_are_refused_and_a_target_is_found(sparse_mission: Mission) -> None:
    fakes = tuple(range(2, 251))  # 249 fakes beside the vehicle, and a ground station
    with HostilePeer("honest", fake_systems=fakes, gcs_systems=(252,)) as peer:
        start = time.monotonic()
        with pytest.raises(MavlinkError) as e:
            connect(peer.url, timeout_s=3)
        assert time.monotonic() - start < HEARTBEAT_WINDOW_S + SLACK_S
        assert e.value.result is MavlinkResult.CONNECTION_FAILED
        assert "heartbeats from 250 vehicle systems (1-250)" in str(e.value)
        assert "--target-system" in str(e.value) and "\n" not in str(e.value)
        items = straight_route(sparse_mission, 5, Flavour.ARDUPILOT)
        with connect(peer.url, timeout_s=3, target_system=1, step_timeout_s=STEP_S) as vehicle:
            assert vehicle.target == (1, 1)
            vehicle.upload(items, timeout_s=TIMEOUT_S)
        assert same_items(peer.stored[MissionType.MISSION], items)
        with pytest.raises(MavlinkError) as e:
            connect(peer.url, timeout_s=0.5, target_system=251)
        assert e.value.result is MavlinkResult.TIMEOUT
        assert "no heartbeat from system 251 in 0.5 s (heard systems 1-250)" in str(e.value)


def test_cli_target_system(
    sparse_mission: Mission, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "route.waypoints"
    write_wpl(src, straight_route(sparse_mission, 4, Flavour.ARDUPILOT))
    with HostilePeer("honest", system_id=7, fake_systems=(1, 2, 3), gcs_systems=(255,)) as peer:
        argv = ["upload", str(src), "--connection", peer.url, "--timeout", "5", "--json"]
        assert main(argv) == 1
        assert (
            "(1-3, 7); choose one with target_system (--target-system)" in capsys.readouterr().err
        )
        assert main([*argv, "--target-system", "7", "--target-component", "1"]) == 0
        assert json.loads(capsys.readouterr().out)["system"] == 7


def test_a_failed_fence_says_what_the_vehicle_holds(sparse_mission: Mission) -> None:
    mission = straight_route(sparse_mission, 6, Flavour.ARDUPILOT)
    sets = [
        (MissionType.MISSION, mission),
        (MissionType.FENCE, fence_items(sparse_mission)),
        (MissionType.RALLY, rally_items(sparse_mission)),
    ]
    with HostilePeer("fence_refuser") as peer:
        with (
            connect(peer.url, timeout_s=3, step_timeout_s=STEP_S, retries=1) as vehicle,
            pytest.raises(MavlinkError) as e,
        ):
            upload_sets(vehicle, sets, timeout_s=TIMEOUT_S)
        assert same_items(peer.stored[MissionType.MISSION], mission)
    assert e.value.call == "upload(fence)" and e.value.result is MavlinkResult.TIMEOUT
    assert (
        "the vehicle holds the new mission (9 items, verified); the fence upload was cancelled: "
        "the vehicle's previous fence is unchanged; rally not sent: it keeps its previous ones"
    ) in str(e.value)


def test_the_deadline_formula() -> None:
    # n items + the count + the ACK, two step timeouts each, and one step's retries besides.
    assert transfer_deadline_s(10, 0.5, 3) == (2 * 12 + 4) * 0.5
    assert transfer_deadline_s(0, 1.5, 5) == 15.0


def test_a_clear_acknowledged_but_not_done_is_an_error(
    sparse_mission: Mission, capsys: pytest.CaptureFixture[str]
) -> None:
    """Accepting ACKs of every type, to every system, while the vehicle keeps its mission."""
    items = straight_route(sparse_mission, 10, Flavour.ARDUPILOT)
    with HostilePeer("clear_liar") as peer:
        with connect(peer.url, timeout_s=3, step_timeout_s=STEP_S, retries=RETRIES) as vehicle:
            vehicle.upload(items, timeout_s=TIMEOUT_S)
            with pytest.raises(MavlinkError, match=r"clear\(mission\) failed") as e:
                vehicle.clear(MissionType.MISSION, timeout_s=TIMEOUT_S)
        assert "the vehicle acknowledged the clear but still holds 13 items" in str(e.value)
        assert same_items(peer.stored[MissionType.MISSION], items)
        link = ["--connection", peer.url, "--timeout", "5", "--step-timeout", "0.5"]
        assert main(["clear", *link]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "still holds 13 items" in err[0], err
