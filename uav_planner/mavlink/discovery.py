"""Connecting to a vehicle: the heartbeats heard on a link, the one vehicle to talk to.

:func:`connect` opens a MAVLink address; :func:`connect_link` does the same on any
:class:`~.transport.Link` (an in-memory one in the protocol tests).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ..errors import MavlinkError, MavlinkResult
from ..vocabulary import Autopilot
from .client import Vehicle
from .transport import Link, PymavlinkLink
from .wire import (
    GCS_COMPONENT_ID,
    GCS_SYSTEM_ID,
    enable_signing,
    gcs_heartbeat,
    is_signed,
    mavlink,
    open_link,
    signing_key,
)

log = logging.getLogger(__name__)


def _key(key: str | bytes | None) -> bytes | None:
    if key is None or isinstance(key, bytes):
        if key is not None and len(key) != 32:
            raise MavlinkError(
                MavlinkResult.SIGNING, "signing", f"a key must be 32 bytes, got {len(key)}"
            )
        return key
    return signing_key(key)


def _id_list(ids: Sequence[int]) -> str:
    """Sorted ids with runs shortened: ``1-3, 7``."""
    runs: list[list[int]] = []
    for i in sorted(set(ids)):
        if runs and i == runs[-1][1] + 1:
            runs[-1][1] = i
        else:
            runs.append([i, i])
    return ", ".join(str(a) if a == b else f"{a}-{b}" for a, b in runs)


HEARTBEAT_WINDOW_S = 1.1
"""How long :func:`connect` listens for other vehicles when no target system is given, seconds:
one heartbeat period and a little, by which every vehicle that heard our first heartbeat has sent
one of its own."""


@dataclass
class _Heard:
    """The heartbeats :func:`connect` heard while listening for a vehicle.

    Attributes
    ----------
    vehicles
        Vehicle system → component → its first heartbeat (of the target component, if any).
    signs
        ``(system, component)`` → ``[signed, unsigned]`` heartbeats, of every vehicle component.
    bad
        Frames refused for a bad or missing signature.
    """

    vehicles: dict[int, dict[int, Any]] = field(default_factory=dict)
    signs: dict[tuple[int, int], list[int]] = field(default_factory=dict)
    bad: int = 0

    def add(self, msg: Any, target_component: int | None) -> bool:
        """Count a HEARTBEAT or BAD_DATA; True if it is a vehicle heartbeat now in ``vehicles``."""
        if msg.get_type() == "BAD_DATA":
            self.bad += "signature" in str(getattr(msg, "reason", ""))
            return False
        if msg.type == mavlink.MAV_TYPE_GCS or msg.autopilot == Autopilot.INVALID:
            return False
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        self.signs.setdefault(src, [0, 0])[0 if is_signed(msg) else 1] += 1
        if target_component is not None and src[1] != target_component:
            return False
        self.vehicles.setdefault(src[0], {}).setdefault(src[1], msg)
        return True

    def only_vehicle(self, call: str) -> Any:
        """The heartbeat of the one vehicle system heard: its autopilot, else its lowest component.

        Raises ``CONNECTION_FAILED`` if several vehicle systems were heard.
        """
        if len(self.vehicles) > 1:
            raise MavlinkError(
                MavlinkResult.CONNECTION_FAILED,
                call,
                f"heartbeats from {len(self.vehicles)} vehicle systems "
                f"({_id_list(list(self.vehicles))}); "
                "choose one with target_system (--target-system)",
            )
        (components,) = self.vehicles.values()
        autopilot = mavlink.MAV_COMP_ID_AUTOPILOT1
        return components[autopilot if autopilot in components else min(components)]

    def no_vehicle(
        self, call: str, timeout_s: float, target_system: int | None, target_component: int | None
    ) -> MavlinkError:
        """The error when no vehicle (or not the target) was heard within ``timeout_s`` seconds."""
        if self.bad:
            return MavlinkError(
                MavlinkResult.SIGNING,
                call,
                f"{self.bad} heartbeats with a bad or missing signature refused in {timeout_s:g} s "
                "(wrong signing key?)",
            )
        if target_system is None and target_component is None:
            return MavlinkError(
                MavlinkResult.TIMEOUT, call, f"no vehicle heartbeat in {timeout_s:g} s"
            )
        wanted = " ".join(
            f"{name} {i}"
            for name, i in (("system", target_system), ("component", target_component))
            if i is not None
        )
        others = sorted({s for s, _ in self.signs})
        also = f" (heard systems {_id_list(others)})" if others else ""
        return MavlinkError(
            MavlinkResult.TIMEOUT, call, f"no heartbeat from {wanted} in {timeout_s:g} s{also}"
        )


def _listen(
    link: Link, timeout_s: float, target_system: int | None, target_component: int | None
) -> tuple[Any | None, _Heard]:
    """Send heartbeats and listen for vehicles' for :func:`connect_link`.

    The wait ends at the first heartbeat from ``target_system``, which comes back with what was
    heard; without a target system, once :data:`HEARTBEAT_WINDOW_S` has passed and a vehicle was
    heard; in any case after ``timeout_s`` seconds. None comes back in place of the target's
    heartbeat when the wait did not end at one.
    """
    heard = _Heard()
    start = link.clock()
    deadline = start + timeout_s
    settled = start + min(HEARTBEAT_WINDOW_S, timeout_s)
    next_beat = 0.0
    while link.clock() < deadline:
        if target_system is None and heard.vehicles and link.clock() >= settled:
            break
        if link.clock() >= next_beat:
            link.send(gcs_heartbeat())
            next_beat = link.clock() + 1.0
        msg = link.recv(["HEARTBEAT", "BAD_DATA"], 0.05)
        if msg is None or not heard.add(msg, target_component):
            continue
        if msg.get_srcSystem() == target_system:
            return msg, heard
    return None, heard


def connect(
    url: str,
    *,
    timeout_s: float = 10.0,
    signing_key: str | bytes | None = None,
    step_timeout_s: float = 1.5,
    retries: int = 5,
    target_system: int | None = None,
    target_component: int | None = None,
    source_system: int = GCS_SYSTEM_ID,
    source_component: int = GCS_COMPONENT_ID,
) -> Vehicle:
    """Open a MAVLink link and wait for a vehicle's heartbeat.

    Parameters
    ----------
    url
        A pymavlink connection string: ``udpout:HOST:PORT`` (the vehicle listens), ``udpin:HOST:PORT``
        (we listen), ``tcp:HOST:PORT``, or a serial device ``/dev/ttyACM0,57600``; MAVSDK's
        ``udp://:14540``, ``tcp://HOST:PORT``, ``serial:///dev/ttyACM0:57600`` and the like too
        (:func:`~uav_planner.mavlink.links.normalise_link`).
    timeout_s
        How long to wait for the heartbeat, seconds.
    signing_key
        MAVLink 2 signing: a passphrase (its SHA-256 is the key, as MAVProxy's), or 32 raw bytes.
        With a key, everything is signed and unsigned or wrongly signed replies are refused.
    step_timeout_s
        How long each protocol step waits for its answer before trying again, seconds.
    retries
        How many times a step is tried again before it is an error.
    target_system, target_component
        The vehicle to talk to; the first heartbeat from it ends the wait. Without a system, the
        link is listened to for :data:`HEARTBEAT_WINDOW_S` (or ``timeout_s`` if shorter): exactly
        one vehicle system must be heard, and of its components the autopilot
        (MAV_COMP_ID_AUTOPILOT1) is taken, else the lowest id. Ground stations (MAV_TYPE_GCS)
        and components without an autopilot are never vehicles.
    source_system, source_component
        Our own MAVLink ids (1–255, 0–255): 255/190 by default, as QGroundControl and Mission
        Planner use; give others when such a ground station shares the vehicle.

    Returns
    -------
    Vehicle
        Connected, with its system/component ids and flavour learned from the heartbeat.

    Raises
    ------
    LinkError
        A malformed address, a missing serial device, or a source id out of range (exit code 2).
    MavlinkError
        ``CONNECTION_FAILED`` (heartbeats from several vehicle systems and no
        ``target_system``: the detail lists their ids), ``TIMEOUT`` (no heartbeat from a
        vehicle, or from the target), ``SIGNING`` (only heartbeats with a bad or missing
        signature came).
    """
    call = f"connect({url})"
    _check_steps(call, step_timeout_s, retries)
    key = _key(signing_key)
    connection = open_link(url, source_system=source_system, source_component=source_component)
    try:
        if key is not None:
            enable_signing(connection, key)
    except BaseException:
        connection.close()
        raise
    return connect_link(
        PymavlinkLink(connection),
        url,
        timeout_s=timeout_s,
        step_timeout_s=step_timeout_s,
        retries=retries,
        target_system=target_system,
        target_component=target_component,
        signed=key is not None,
    )


def _check_steps(call: str, step_timeout_s: float, retries: int) -> None:
    if not (step_timeout_s > 0 and math.isfinite(step_timeout_s)) or retries < 0:
        raise MavlinkError(
            MavlinkResult.PROTOCOL, call, "step timeout must be > 0 and retries >= 0"
        )


def connect_link(
    link: Link,
    name: str = "link",
    *,
    timeout_s: float = 10.0,
    step_timeout_s: float = 1.5,
    retries: int = 5,
    target_system: int | None = None,
    target_component: int | None = None,
    signed: bool = False,
) -> Vehicle:
    """Wait for a vehicle's heartbeat on an open ``link`` and talk to it, as :func:`connect`.

    Parameters
    ----------
    link
        Any :class:`~.transport.Link`: a :class:`~.transport.PymavlinkLink`, or one end of a
        :func:`~.transport.memory_pair`. It is closed if no vehicle is found.
    name
        What the errors and :attr:`Vehicle.url` call the link.
    timeout_s, step_timeout_s, retries, target_system, target_component
        As :func:`connect` (seconds of the link's clock).
    signed
        Whether the link signs what it sends (:func:`connect` with a key): the timeout errors
        then suspect a wrong key.

    Returns
    -------
    Vehicle
        Connected, with its system/component ids and flavour learned from the heartbeat.

    Raises
    ------
    MavlinkError
        As :func:`connect`.
    """
    call = f"connect({name})"
    _check_steps(call, step_timeout_s, retries)
    try:
        chosen, heard = _listen(link, timeout_s, target_system, target_component)
        if chosen is None and target_system is None and heard.vehicles:
            chosen = heard.only_vehicle(call)
        if chosen is None:
            raise heard.no_vehicle(call, timeout_s, target_system, target_component)
        src = (chosen.get_srcSystem(), chosen.get_srcComponent())
        log.info(
            "connected to system %d component %d (autopilot %d) on %s",
            *src,
            chosen.autopilot,
            name,
        )
        return Vehicle(
            link,
            name,
            chosen,
            step_timeout_s=step_timeout_s,
            retries=retries,
            signed=signed,
            signed_heartbeats=heard.signs[src][0],
            unsigned_heartbeats=heard.signs[src][1],
        )
    except BaseException:
        link.close()
        raise
