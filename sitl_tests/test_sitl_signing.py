"""MAVLink 2 signing: a signed link works; a wrong or missing key is refused on both sides."""

from __future__ import annotations

import pytest
from sitl_helpers import MakeSim, same_items, straight_route

from uav_planner.errors import MavlinkError, MavlinkResult
from uav_planner.mavlink.client import connect
from uav_planner.mavlink.wire import signing_key
from uav_planner.mission import Flavour, Mission

KEY = "correct horse battery staple"


def test_signed_link_works(make_sim: MakeSim, sparse_mission: Mission) -> None:
    sim = make_sim(signing_key=signing_key(KEY))
    items = straight_route(sparse_mission, 20, Flavour.ARDUPILOT)
    with connect(sim.client_url, timeout=3, signing_key=KEY) as vehicle:
        vehicle.upload(items)
    assert same_items(sim.items(0), items)
    assert sim.stats().rejected_signature == 0


def test_hex_key_equals_its_bytes(make_sim: MakeSim, sparse_mission: Mission) -> None:
    raw = bytes(range(32))
    assert signing_key(raw.hex()) == raw  # 64 hex digits are the key itself, not a passphrase
    sim = make_sim(signing_key=raw)
    items = straight_route(sparse_mission, 3, Flavour.ARDUPILOT)
    with connect(sim.client_url, timeout=3, signing_key=raw.hex()) as vehicle:
        vehicle.upload(items)
    assert same_items(sim.items(0), items)
    assert sim.stats().rejected_signature == 0


def test_client_refuses_a_vehicle_with_another_key(make_sim: MakeSim) -> None:
    sim = make_sim(signing_key=signing_key("the vehicle's key"))
    with pytest.raises(MavlinkError) as e:
        connect(sim.client_url, timeout=1.2, signing_key=KEY)
    assert e.value.result is MavlinkResult.SIGNING and "wrong signing key" in str(e.value)
    assert sim.stats().rejected_signature > 0  # and the vehicle refused our heartbeats


def test_client_refuses_an_unsigned_vehicle(make_sim: MakeSim) -> None:
    sim = make_sim()
    with pytest.raises(MavlinkError) as e:
        connect(sim.client_url, timeout=1.2, signing_key=KEY)
    assert e.value.result is MavlinkResult.SIGNING


def test_vehicle_refuses_unsigned_commands(make_sim: MakeSim, sparse_mission: Mission) -> None:
    sim = make_sim(signing_key=signing_key(KEY))
    # Without a key the client does not check signatures, so it hears the heartbeat ...
    with (
        connect(sim.client_url, timeout=3, step_timeout_s=0.1, retries=2) as vehicle,
        pytest.raises(MavlinkError) as e,
    ):
        vehicle.upload(straight_route(sparse_mission, 3, Flavour.ARDUPILOT))
    # ... but the vehicle drops every unsigned command.
    assert e.value.result is MavlinkResult.TIMEOUT
    assert "the vehicle signs its messages" in str(e.value)
    assert sim.stats().rejected_signature > 0 and sim.items(0) == []


def test_vehicle_refuses_a_wrong_key_mid_session(
    make_sim: MakeSim, sparse_mission: Mission
) -> None:
    sim = make_sim(signing_key=signing_key(KEY))
    # 3 tries of 0.4 s span a tick of the vehicle's 1 Hz streams, whose refused replies say why.
    with connect(
        sim.client_url, timeout=3, signing_key=KEY, step_timeout_s=0.4, retries=2
    ) as vehicle:
        vehicle.link.setup_signing(signing_key("not the key"), sign_outgoing=True)
        before = sim.stats().rejected_signature
        with pytest.raises(MavlinkError) as e:
            vehicle.upload(straight_route(sparse_mission, 3, Flavour.ARDUPILOT))
    assert e.value.result is MavlinkResult.SIGNING
    assert sim.stats().rejected_signature > before and sim.items(0) == []
