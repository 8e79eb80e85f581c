"""Hostile vehicles on download and verify: every read-back ends in time, with a typed error.

A peer takes the upload honestly, then misbehaves when the ground station reads the items:
items with wrong numbers or of another mission type, counts that are huge, change or never stop,
items with infinite fields. Each download, and each verifying upload, ends within its overall
timeout with a typed error naming what the peer did. Items sent as the deprecated float
MISSION_ITEM, and NaN parameters, are legitimate and come through.

Each test runs under an alarm, so that a client that hangs fails the test instead of stalling the
suite.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Iterator
from dataclasses import replace

import pytest
from hostile_peers import HostilePeer
from sitl_helpers import same_items, straight_route
from time_limit import time_limit

from uav_planner.errors import MavlinkError, MavlinkResult
from uav_planner.mavlink.client import transfer_deadline_s
from uav_planner.mavlink.discovery import connect
from uav_planner.mavlink.wire import through_float
from uav_planner.mission import Flavour, Mission, MissionItem
from uav_planner.vocabulary import MissionType

BOUND_S = 20.0
"""No test here may run longer, seconds."""
STEP_S, RETRIES, TIMEOUT_S = 0.5, 3, 5.0
"""The settings of the issue's runs: ``--timeout 5 --step-timeout 0.5 --retries 3``."""
SLACK_S = 1.5
"""Room over a bound for a loaded machine, seconds."""
QUICK_S = (RETRIES + 1) * STEP_S
"""A peer that talks without progress is named before one step's retries are spent, seconds."""


@pytest.fixture(autouse=True)
def bounded() -> Iterator[None]:
    """Fail a test that runs past :data:`BOUND_S`."""
    with time_limit(BOUND_S):
        yield


def _items(mission: Mission) -> list[MissionItem]:
    return straight_route(mission, 10, Flavour.ARDUPILOT)  # 13 items


# kind → (result, what the error says, seconds it may take)
CASES: dict[str, tuple[MavlinkResult, str, float]] = {
    "dl_past_end": (
        MavlinkResult.PROTOCOL,
        r"the vehicle sent 13 items past the end \(item 1[3-9] of 13, numbered 0 to 12\) "
        r"without sending item 0 of 13",
        QUICK_S,
    ),
    "dl_huge_seq": (
        MavlinkResult.PROTOCOL,
        r"sent 13 items past the end \(item 65535 of 13, numbered 0 to 12\)",
        QUICK_S,
    ),
    "dl_repeat": (
        MavlinkResult.PROTOCOL,
        r"sent 13 items already received \(item 0 again\) without sending item 1 of 13",
        QUICK_S,
    ),
    "dl_out_of_order": (
        MavlinkResult.PROTOCOL,
        r"sent 13 items out of order \(item 1 when item 0 was asked for\)",
        QUICK_S,
    ),
    "dl_out_of_order_once": (
        MavlinkResult.TIMEOUT,
        r"no item 0 of 13 after 4 tries of 0\.5 s \(meanwhile the vehicle sent [45] items out "
        r"of order\)",
        TIMEOUT_S,
    ),
    "dl_other_type": (
        MavlinkResult.PROTOCOL,
        r"sent 13 messages of another mission type \(MISSION_ITEM_INT for fence\) without "
        r"sending item 0 of 13",
        QUICK_S,
    ),
    "dl_count_changes": (
        MavlinkResult.PROTOCOL,
        r"the vehicle changed its count from 13 to 15 during the download \(at item 3\)",
        QUICK_S,
    ),
    "dl_count_flood": (
        MavlinkResult.PROTOCOL,
        r"sent 13 repeated MISSION_COUNTs \(13 items\) without sending item 0 of 13",
        QUICK_S,
    ),
    "dl_count_65535": (
        MavlinkResult.TIMEOUT,
        r"no item 0 of 65535 after 4 tries of 0\.5 s$",
        QUICK_S,
    ),
    "dl_inf": (
        MavlinkResult.PROTOCOL,
        r"the vehicle sent item 2 \(\w+\) with param1 = inf, not a number",
        QUICK_S,
    ),
    "dl_nan_z": (
        MavlinkResult.PROTOCOL,
        r"the vehicle sent item 2 \(\w+\) with z = nan, not a finite number",
        QUICK_S,
    ),
}


def _check_time(took: float, bound: float, what: str) -> None:
    # Never past the overall timeout, and a misbehaving peer is named long before it.
    assert took < min(bound, TIMEOUT_S) + SLACK_S, (what, took)


@pytest.mark.parametrize("kind", sorted(CASES))
def test_a_hostile_download_ends_in_time_naming_the_peer(
    sparse_mission: Mission, kind: str
) -> None:
    result, what, bound = CASES[kind]
    items = _items(sparse_mission)
    with HostilePeer(kind) as peer:
        peer.stored[MissionType.MISSION] = items
        with connect(peer.url, timeout_s=3, step_timeout_s=STEP_S, retries=RETRIES) as vehicle:
            start = time.monotonic()
            with pytest.raises(MavlinkError) as e:
                vehicle.download(timeout_s=TIMEOUT_S)
            took = time.monotonic() - start
            assert e.value.result is result, e.value
            assert e.value.call == "download(mission)"
            assert re.search(what, e.value.detail), e.value
            _check_time(took, bound, kind)
            peer.kind = "honest"
            assert same_items(vehicle.download(timeout_s=TIMEOUT_S), items)


@pytest.mark.parametrize("kind", sorted(CASES))
def test_a_hostile_read_back_fails_the_upload_in_time(sparse_mission: Mission, kind: str) -> None:
    result, what, bound = CASES[kind]
    if kind == "dl_count_65535":  # the verify knows how many items to expect
        result, what = (
            MavlinkResult.VERIFY_MISMATCH,
            "uploaded 13 items but the vehicle holds 65535",
        )
    items = _items(sparse_mission)
    with (
        HostilePeer(kind) as peer,
        connect(peer.url, timeout_s=3, step_timeout_s=STEP_S, retries=RETRIES) as vehicle,
    ):
        start = time.monotonic()
        with pytest.raises(MavlinkError) as e:
            vehicle.upload(items, timeout_s=TIMEOUT_S)
        took = time.monotonic() - start
        assert e.value.result is result, e.value
        assert e.value.call == "upload(mission)"
        assert e.value.detail.startswith("reading the items back: "), e.value
        assert re.search(what, e.value.detail), e.value
        # The upload itself takes a few round trips on top of the read-back.
        _check_time(took, bound + 1.0, kind)
        peer.kind = "honest"
        vehicle.upload(items, timeout_s=TIMEOUT_S)
    assert same_items(peer.stored[MissionType.MISSION], items)


def test_float_mission_items_are_accepted(sparse_mission: Mission) -> None:
    items = _items(sparse_mission)
    with (
        HostilePeer("dl_float") as peer,
        connect(peer.url, timeout_s=3, step_timeout_s=STEP_S, retries=RETRIES) as vehicle,
    ):
        vehicle.upload(items, timeout_s=TIMEOUT_S)  # verified at float32 precision
        got = vehicle.download(timeout_s=TIMEOUT_S)
    assert same_items(got, [through_float(it) for it in items])
    # float32 degrees carry about 7 digits: at 47° one step is 3.8e-6°, so a position moves by
    # at most half of that (19 units of 1e-7°, 20 cm).
    assert all(max(abs(a.x - b.x), abs(a.y - b.y)) <= 19 for a, b in zip(got, items, strict=True))
    assert any((a.x, a.y) != (b.x, b.y) for a, b in zip(got, items, strict=True))


def test_nan_parameters_come_through(sparse_mission: Mission) -> None:
    # NaN is the protocol's "unset" for a float parameter.
    items = [replace(it, param3=math.nan, param4=math.nan) for it in _items(sparse_mission)]
    with (
        HostilePeer("honest") as peer,
        connect(peer.url, timeout_s=3, step_timeout_s=STEP_S, retries=RETRIES) as vehicle,
    ):
        vehicle.upload(items, timeout_s=TIMEOUT_S)
        got = vehicle.download(timeout_s=TIMEOUT_S)
    assert all(math.isnan(it.param3) and math.isnan(it.param4) for it in got)
    assert same_items(got, items)


def test_a_huge_count_without_a_timeout_ends_by_the_step_retries(sparse_mission: Mission) -> None:
    # Without timeout_s the deadline of 65535 items is hours; the silent step ends it.
    with HostilePeer("dl_count_65535") as peer:
        peer.stored[MissionType.MISSION] = _items(sparse_mission)
        with connect(peer.url, timeout_s=3, step_timeout_s=0.2, retries=1) as vehicle:
            start = time.monotonic()
            with pytest.raises(MavlinkError) as e:
                vehicle.download()
            took = time.monotonic() - start
    assert transfer_deadline_s(0xFFFF, 0.2, 1) > 3600
    assert e.value.result is MavlinkResult.TIMEOUT and "no item 0 of 65535" in str(e.value)
    assert took < 2 * 0.2 + SLACK_S
