"""MAVLink 2 signing: a signed link works; a wrong or missing key is refused on both sides."""

from __future__ import annotations

import hashlib
import socket
import time
from pathlib import Path

import pytest
from sitl_helpers import MakeSim, held_as_sent, straight_route

from uav_planner.cli import main
from uav_planner.errors import MavlinkError, MavlinkResult
from uav_planner.io.wpl import write_wpl
from uav_planner.mavlink.discovery import connect
from uav_planner.mavlink.wire import (
    GCS_COMPONENT_ID,
    GCS_SYSTEM_ID,
    mavlink,
    open_link,
    signing_key,
)
from uav_planner.mission import Flavour, Mission

KEY = "correct horse battery staple"


def test_signed_link_works(make_sim: MakeSim, sparse_mission: Mission) -> None:
    sim = make_sim(signing_key=signing_key(KEY))
    items = straight_route(sparse_mission, 20, Flavour.ARDUPILOT)
    with connect(sim.client_url, timeout_s=3, signing_key=KEY) as vehicle:
        vehicle.upload(items)
    assert held_as_sent(sim.items(0), items, sim.config.flavour)
    assert sim.stats().rejected_signature == 0


def test_raw_key_bytes_and_hex_text_as_a_passphrase(
    make_sim: MakeSim, sparse_mission: Mission
) -> None:
    raw = bytes(range(32))
    # As MAVProxy: text is always hashed, so 64 hex digits and a 63-digit typo are both
    # passphrases, never a raw key; raw keys are bytes.
    assert signing_key(raw.hex()) == hashlib.sha256(raw.hex().encode()).digest()
    assert signing_key(raw.hex()[:63]) == hashlib.sha256(raw.hex()[:63].encode()).digest()
    sim = make_sim(signing_key=raw)
    items = straight_route(sparse_mission, 3, Flavour.ARDUPILOT)
    with connect(sim.client_url, timeout_s=3, signing_key=raw) as vehicle:
        vehicle.upload(items)
    assert held_as_sent(sim.items(0), items, sim.config.flavour)
    assert sim.stats().rejected_signature == 0
    with pytest.raises(MavlinkError) as e:
        connect(sim.client_url, timeout_s=1.2, signing_key=raw.hex())
    assert e.value.result is MavlinkResult.SIGNING


def test_a_forged_far_future_timestamp_locks_nobody_out(
    make_sim: MakeSim, sparse_mission: Mission
) -> None:
    sim = make_sim(signing_key=signing_key(KEY))
    forger = open_link(
        sim.client_url, source_system=GCS_SYSTEM_ID, source_component=GCS_COMPONENT_ID
    )
    try:
        forger.setup_signing(signing_key("a guess"), sign_outgoing=True)
        for link_id in range(256):  # every stream the real ground station could use
            forger.mav.signing.link_id = link_id
            forger.mav.signing.timestamp = 2**48 - 2
            forger.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, 8, 0, 0, 0)
        time.sleep(0.3)
    finally:
        forger.close()
    assert sim.stats().rejected_signature >= 256
    items = straight_route(sparse_mission, 4, Flavour.ARDUPILOT)
    with connect(sim.client_url, timeout_s=3, signing_key=KEY, step_timeout_s=0.3) as vehicle:
        vehicle.upload(items)
    assert held_as_sent(sim.items(0), items, sim.config.flavour)


def test_a_recorded_upload_replayed_into_a_restarted_vehicle_is_refused(
    make_sim: MakeSim, sparse_mission: Mission
) -> None:
    first = make_sim(signing_key=signing_key(KEY))
    items = straight_route(sparse_mission, 4, Flavour.ARDUPILOT)
    recorded: list[bytes] = []
    with connect(first.client_url, timeout_s=3, signing_key=KEY) as vehicle:
        link = vehicle.link.connection  # type: ignore[attr-defined]
        send = link.write

        def record(buf: bytes) -> None:
            recorded.append(bytes(buf))
            send(buf)

        link.write = record
        vehicle.upload(items, verify=False)
    assert held_as_sent(first.items(0), items, first.config.flavour)
    first.stop()
    restarted = make_sim(signing_key=signing_key(KEY))
    host, port = restarted.client_url.split(":")[1:]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for buf in recorded:
            s.sendto(buf, (host, int(port)))
            time.sleep(0.01)
        time.sleep(0.3)
    assert restarted.items(0) == [] and restarted.stats().uploads == 0
    assert restarted.stats().rejected_signature >= len(recorded)


def test_client_refuses_a_vehicle_with_another_key(make_sim: MakeSim) -> None:
    sim = make_sim(signing_key=signing_key("the vehicle's key"))
    with pytest.raises(MavlinkError) as e:
        connect(sim.client_url, timeout_s=1.2, signing_key=KEY)
    assert e.value.result is MavlinkResult.SIGNING and "wrong signing key" in str(e.value)
    assert sim.stats().rejected_signature > 0  # and the vehicle refused our heartbeats


def test_client_refuses_an_unsigned_vehicle(make_sim: MakeSim) -> None:
    sim = make_sim()
    with pytest.raises(MavlinkError) as e:
        connect(sim.client_url, timeout_s=1.2, signing_key=KEY)
    assert e.value.result is MavlinkResult.SIGNING


def test_vehicle_refuses_unsigned_commands(make_sim: MakeSim, sparse_mission: Mission) -> None:
    sim = make_sim(signing_key=signing_key(KEY))
    # Without a key the client does not check signatures, so it hears the heartbeat ...
    with (
        connect(sim.client_url, timeout_s=3, step_timeout_s=0.3, retries=2) as vehicle,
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
        sim.client_url, timeout_s=3, signing_key=KEY, step_timeout_s=0.4, retries=2
    ) as vehicle:
        vehicle.link.connection.setup_signing(  # type: ignore[attr-defined]
            signing_key("not the key"), sign_outgoing=True
        )
        before = sim.stats().rejected_signature
        with pytest.raises(MavlinkError) as e:
            vehicle.upload(straight_route(sparse_mission, 3, Flavour.ARDUPILOT))
    assert e.value.result is MavlinkResult.SIGNING
    assert sim.stats().rejected_signature > before and sim.items(0) == []


def test_cli_key_from_a_file_or_the_environment(
    make_sim: MakeSim,
    sparse_mission: Mission,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    sim = make_sim(signing_key=signing_key(KEY))
    src = tmp_path / "route.waypoints"
    write_wpl(src, straight_route(sparse_mission, 3, Flavour.ARDUPILOT))
    key_file = tmp_path / "key"
    key_file.write_text(KEY + "\n")
    argv = ["upload", str(src), "--connection", sim.client_url, "--timeout", "3"]
    assert main([*argv, "--signing-key-file", str(key_file)]) == 0
    monkeypatch.setenv("UAV_PLANNER_SIGNING_KEY", KEY)
    assert main(argv) == 0
    assert sim.stats().uploads == 2
    capsys.readouterr()
    assert main([*argv, "--signing-key", KEY, "--signing-key-file", str(key_file)]) == 2
    assert "not allowed with argument" in capsys.readouterr().err
    assert main([*argv, "--signing-key-file", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "none: no such file" in err[0]
    (tmp_path / "empty").write_text("\n")
    assert main([*argv, "--signing-key-file", str(tmp_path / "empty")]) == 2
    assert "first line (the passphrase) is empty" in capsys.readouterr().err
