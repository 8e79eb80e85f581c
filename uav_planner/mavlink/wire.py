"""What the client and the simulated vehicle share on the wire.

Links, signing keys, item conversion and item comparison. ``mavlink`` is pymavlink's MAVLink 2
ArduPilot dialect, imported directly: the dialect ``mavutil`` loaded for the process (MAVLink 1
unless ``MAVLINK20`` was set before it was imported) is neither used nor changed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import hmac
import math
import socket
import struct
import time
from collections.abc import Callable
from typing import Any

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ..errors import LinkError, MavlinkError, MavlinkResult
from ..mission import MissionItem
from ..vocabulary import Autopilot, position_scale
from .links import is_serial, parse_link_url, serial_problem

GCS_SYSTEM_ID = 255
"""The ground station's MAVLink system id (the usual one)."""
GCS_COMPONENT_ID = mavlink.MAV_COMP_ID_MISSIONPLANNER
"""The ground station's MAVLink component id."""

_EPOCH_2015_S = 1420070400
"""1 January 2015 GMT in Unix seconds: the origin of MAVLink 2 signing timestamps."""
_NEW_STREAM_GRACE = 60 * 100_000
"""How far (10 µs units: one minute) a new stream may lag our timestamp, as the signing spec says."""


def signing_key(text: str) -> bytes:
    """The 32-byte MAVLink 2 signing secret for a passphrase, hashed as MAVProxy hashes it.

    MAVProxy's ``signing setup`` always takes SHA-256 of the passphrase, whatever it looks like,
    so the same text sets up the same key in both tools; 64 hexadecimal digits are a passphrase
    too (a raw 32-byte key is given as ``bytes`` in the Python API instead).

    Parameters
    ----------
    text
        The passphrase (UTF-8).

    Returns
    -------
    bytes
        ``sha256(text)``, the 32-byte secret.

    Raises
    ------
    MavlinkError
        ``SIGNING`` if ``text`` is empty or not text.
    """
    if not text:
        raise MavlinkError(MavlinkResult.SIGNING, "signing", "the signing key is empty")
    try:
        data = text.encode("utf-8", "surrogateescape")  # undecodable argv bytes as they were
    except UnicodeEncodeError:
        raise MavlinkError(
            MavlinkResult.SIGNING, "signing", "the signing key is not valid UTF-8 text"
        ) from None
    return hashlib.sha256(data).digest()


def open_link(url: str, *, source_system: int, source_component: int) -> Any:
    """Open a pymavlink connection from any form :func:`~.links.normalise_link` takes.

    Raises
    ------
    LinkError
        The address is malformed, the serial device does not exist or is not one, or a source
        id is out of range (bad input: exit code 2).
    MavlinkError
        ``CONNECTION_FAILED`` if the address cannot be opened.
    """
    call = f"connect({url})"
    if not (1 <= source_system <= 255 and 0 <= source_component <= 255):
        raise LinkError(
            call,
            f"source system {source_system} / component {source_component} is outside "
            "1-255 / 0-255",
        )
    try:
        device, baud = parse_link_url(url)
    except ValueError as e:
        raise LinkError(call, str(e)) from None
    if is_serial(device) and (problem := serial_problem(device)) is not None:
        raise LinkError(call, problem)
    try:
        link = mavutil.mavlink_connection(
            device,
            baud=baud,
            source_system=source_system,
            source_component=source_component,
            autoreconnect=False,
            retries=1,  # one TCP connect attempt: pymavlink otherwise sleeps and prints between tries
        )
        if device.startswith("udpin:"):
            _bind_exclusive(link, int(device.rsplit(":", 1)[1]))
    except (OSError, ValueError, mavlink.MAVError, mavutil.mavlink.MAVError) as e:
        raise MavlinkError(MavlinkResult.CONNECTION_FAILED, call, str(e)) from None
    _speak_mavlink2(link)
    return link


def _speak_mavlink2(link: Any) -> None:
    """Give a pymavlink connection a MAVLink 2 codec of its own.

    ``mavlink_connection`` builds its codec from the dialect ``mavutil`` holds for the whole
    process, and switches that dialect for everyone when it first hears a MAVLink 2 frame; with
    a codec of its own (and the switch off) this link speaks MAVLink 2 and nothing else changes.
    """
    link.mav = mavlink.MAVLink(
        link, srcSystem=link.source_system, srcComponent=link.source_component
    )
    link.mav.robust_parsing = link.robust_parsing
    link.WIRE_PROTOCOL_VERSION = mavlink.WIRE_PROTOCOL_VERSION
    link.first_byte = False  # pymavlink's auto_mavlink_version would reload the global dialect


def _bind_exclusive(link: Any, port: int) -> None:
    """Bind a ``udpin`` link's socket again without SO_REUSEADDR.

    pymavlink sets SO_REUSEADDR, with which Linux lets two UDP sockets bind the same port: a
    port-0 bind can then be handed a port that another process's vehicle already uses, and the
    two links talk across each other. Without it a port belongs to one socket.
    """
    host = link.port.getsockname()[0]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        if port:  # the fixed port must be free once our own reusable socket is gone
            link.port.close()
        sock.bind((host, port))
    except OSError:
        sock.close()
        raise
    if not port:
        link.port.close()
    sock.setblocking(False)
    sock.set_inheritable(False)
    link.port = sock
    link.fd = sock.fileno()


def signing_timestamp(unix_s: float | None = None) -> int:
    """A MAVLink 2 signing timestamp: 10 µs units since 1 January 2015 GMT.

    Parameters
    ----------
    unix_s
        Unix time, seconds; now (the wall clock) when omitted.

    Returns
    -------
    int
        The timestamp, 10 µs units.
    """
    now = time.time() if unix_s is None else unix_s
    return max(0, int((now - _EPOCH_2015_S) * 100_000))


def enable_signing(link: Any, key: bytes, *, refuse_before_now: bool = False) -> None:
    """Sign everything ``link`` sends with ``key`` and refuse every unsigned or badly signed packet.

    Refused packets come out of ``recv_match`` as ``BAD_DATA`` with reason "Invalid signature".
    pymavlink's own check stores a packet's timestamp before it checks the signature, so one
    forged packet stamped 2⁴⁸ − 1 would lock its stream out; the check installed here takes a
    timestamp only from a packet whose signature is good.

    Parameters
    ----------
    link
        A pymavlink connection.
    key
        The 32-byte secret.
    refuse_before_now
        Also refuse every timestamp from before this call, on every stream: for a vehicle that
        has just started, so that nothing recorded before it started can be replayed into it.
        The timestamp floor is the wall clock, as the signing spec asks of systems with a clock;
        a ground station whose timestamps lag catches up from the vehicle's first signed packet.
    """

    def refuse(_mav: Any, _msg_id: int) -> bool:
        return False

    link.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=refuse)
    floor = signing_timestamp() if refuse_before_now else -1
    link.mav.check_signature = _signature_check(link.mav, floor)


def _signature_check(mav: Any, floor: int) -> Callable[[bytearray, int, int], bool]:
    """The signature check of pymavlink's ``check_signature``, in the spec's order: signature first."""
    signing = mav.signing

    def check(msgbuf: bytearray, src_system: int, src_component: int) -> bool:
        expected = hashlib.sha256(signing.secret_key + bytes(msgbuf[:-6])).digest()[:6]
        if not hmac.compare_digest(expected, bytes(msgbuf[-6:])):
            return False
        low, high = mav.mav_sign_unpacker.unpack(msgbuf[-12:-6])
        timestamp = low + (high << 32)
        stream = (msgbuf[-13], src_system, src_component)
        last = signing.stream_timestamps.get(stream)
        if last is not None:
            if timestamp <= last:
                return False  # a replay, or an older packet of the stream
        elif timestamp <= floor or timestamp + _NEW_STREAM_GRACE < signing.timestamp:
            return False  # a new stream from before we started, or more than a minute behind
        signing.stream_timestamps[stream] = timestamp
        signing.timestamp = max(signing.timestamp, timestamp)
        return True

    return check


def is_signed(msg: Any) -> bool:
    """Whether a received message carried a MAVLink 2 signature (checked or not)."""
    header = getattr(msg, "_header", None)
    return bool(header is not None and header.incompat_flags & mavlink.MAVLINK_IFLAG_SIGNED)


def item_from_msg(msg: Any) -> MissionItem:
    """A MISSION_ITEM_INT or (deprecated, float) MISSION_ITEM message as a :class:`MissionItem`."""
    x, y = msg.x, msg.y
    if msg.get_type() == "MISSION_ITEM":
        scale = position_scale(msg.frame)
        x, y = round(x * scale), round(y * scale)
    return MissionItem(
        command=int(msg.command),
        frame=int(msg.frame),
        x=int(x),
        y=int(y),
        z=float(msg.z),
        param1=float(msg.param1),
        param2=float(msg.param2),
        param3=float(msg.param3),
        param4=float(msg.param4),
        autocontinue=bool(msg.autocontinue),
        mission_type=int(msg.mission_type),
    )


def through_float(item: MissionItem) -> MissionItem:
    """``item`` as it comes back through a float MISSION_ITEM: x/y rounded to float32 degrees.

    A vehicle that answers with the deprecated MISSION_ITEM carries positions as float32, about
    7 digits; a verify compares what was uploaded, passed through the same rounding, with what
    came back.
    """
    scale = position_scale(item.frame)
    x, y = (struct.unpack("<f", struct.pack("<f", v / scale))[0] for v in (item.x, item.y))
    return dataclasses.replace(item, x=round(x * scale), y=round(y * scale))


def gcs_heartbeat() -> Any:
    """A ground station's HEARTBEAT (MAV_TYPE_GCS, no autopilot, active), to send."""
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_GCS, Autopilot.INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3
    )


def item_message(
    item: MissionItem,
    seq: int,
    target: tuple[int, int],
    *,
    current: int = 0,
    as_float: bool = False,
) -> Any:
    """``item`` as MISSION_ITEM_INT number ``seq`` to ``target`` ``(system, component)``.

    With ``as_float``, as the deprecated float MISSION_ITEM (positions in degrees).
    """
    if as_float:
        scale = position_scale(item.frame)
        kind, x, y = mavlink.MAVLink_mission_item_message, item.x / scale, item.y / scale
    else:
        kind, x, y = mavlink.MAVLink_mission_item_int_message, item.x, item.y
    return kind(
        target[0],
        target[1],
        seq,
        item.frame,
        item.command,
        current,
        int(item.autocontinue),
        item.param1,
        item.param2,
        item.param3,
        item.param4,
        x,
        y,
        item.z,
        item.mission_type,
    )


def _same_float(a: float, b: float) -> bool:
    # Parameters travel as float32, so a value comes back rounded to about 7 digits.
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-6)


def item_differences(sent: MissionItem, got: MissionItem) -> list[str]:
    """The fields in which ``got`` differs from ``sent``; empty if they match.

    Integers are compared exactly, floats to float32 precision (NaN equals NaN).
    """
    diffs = [  # ids as numbers, whether they came as enum members or as ints
        f"{name} {getattr(sent, name)} != {getattr(got, name)}"
        for name in ("command", "frame", "x", "y", "autocontinue", "mission_type")
        if getattr(sent, name) != getattr(got, name)
    ]
    diffs += [
        f"{name} {getattr(sent, name)!r} != {getattr(got, name)!r}"
        for name in ("z", "param1", "param2", "param3", "param4")
        if not _same_float(getattr(sent, name), getattr(got, name))
    ]
    return diffs


def mission_result(value: int) -> MavlinkResult:
    """The :class:`MavlinkResult` of a MAV_MISSION_RESULT value (unknown values: ``MAV_MISSION_ERROR``)."""
    if 0 <= value < MavlinkResult.TIMEOUT and value in MavlinkResult._value2member_map_:
        return MavlinkResult(value)
    return MavlinkResult.MAV_MISSION_ERROR


def result_name(value: int) -> str:
    """The MAV_MISSION_RESULT name of ``value`` (``MAV_MISSION_NO_SPACE``), or the number."""
    result = mission_result(value)
    return result.name if result == value else f"MAV_MISSION_RESULT {value}"


Progress = Callable[[int, int], None]
"""Progress callback: ``(items done, items in all)``."""


def command_name(command: int) -> str:
    """A MAV_CMD by its name without the prefix (``NAV_WAYPOINT``), else ``command N``."""
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry is not None else f"command {command}"
