"""Hostile vehicles for the client's tests, each misbehaving in one way.

Each peer is pymavlink on a 127.0.0.1 UDP socket, looking like a vehicle.

A peer listens on a free port (the client connects with :attr:`HostilePeer.url`), learns the
ground station's address from its datagrams, sends a heartbeat every 0.2 s and answers by
its :attr:`HostilePeer.kind`, which a test may change to ``"honest"`` to check that a normal
upload goes through afterwards.
"""

from __future__ import annotations

import contextlib
import functools
import math
import random
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from uav_planner.mavlink.wire import item_from_msg, item_message, mavlink
from uav_planner.mission import MissionItem

UPLOAD_KINDS = ("past_end", "ack_flood", "same_item", "cycle", "garbage", "fence_refuser", "honest")
"""What a peer can do after MISSION_COUNT.

In order: ask for items past the end, flood accepting ACKs, ask for item 0 forever, ask for the
items in a circle forever, bury its answers in junk (partial frames that swallow the answer after
them, and a forged signed heartbeat first), take the mission but never answer a fence upload or a
request for a type it does not hold, or follow the protocol.
"""
DOWNLOAD_KINDS = (
    "dl_past_end",
    "dl_huge_seq",
    "dl_repeat",
    "dl_out_of_order",
    "dl_out_of_order_once",
    "dl_other_type",
    "dl_count_65535",
    "dl_count_changes",
    "dl_count_flood",
    "dl_inf",
    "dl_nan_z",
    "dl_float",
)
"""What a peer can do when the ground station downloads; each takes an upload honestly.

When asked for an item, the first five flood the ground station with an item numbered otherwise
(past the end, 65535, item 0 again, the next one; the fifth sends that next item once per request
instead), ``dl_other_type`` floods it with the right item marked as a fence item. The count kinds
announce 65535 items and answer nothing more, announce two more items when asked for item 3, or
flood the right count and send no items. ``dl_inf`` and ``dl_nan_z`` send item 2 with param1 =
inf or z = NaN; ``dl_float`` answers with the deprecated float MISSION_ITEM, as the protocol
allows.
"""
CLEAR_KINDS = ("clear_liar",)
"""What a peer can do when told to clear a list: ``clear_liar`` keeps its items and floods the
ground station with accepting ACKs of every mission type, some addressed to another system."""
KINDS = UPLOAD_KINDS + DOWNLOAD_KINDS + CLEAR_KINDS
"""Every kind of peer."""


class _Out:
    """The file pymavlink's encoder writes to: one datagram per frame, to the ground station."""

    def __init__(self, peer: HostilePeer) -> None:
        self._peer = peer

    def write(self, buf: bytes) -> None:
        self._peer.send_raw(bytes(buf))


class HostilePeer:
    """A misbehaving vehicle (system ``system_id``, component 1, ArduPilot) on 127.0.0.1.

    Parameters
    ----------
    kind
        One of :data:`KINDS`.
    system_id
        The vehicle's system id.
    fake_systems
        More system ids whose heartbeats are sent too (they answer nothing), and
        ``gcs_systems``, ids that beat as ground stations.
    seed
        Seed of the junk generator.
    """

    def __init__(
        self,
        kind: str,
        *,
        system_id: int = 1,
        fake_systems: tuple[int, ...] = (),
        gcs_systems: tuple[int, ...] = (),
        seed: int = 0,
    ) -> None:
        if kind not in KINDS:
            raise ValueError(f"unknown kind {kind!r}")
        self.kind = kind
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self._sock.settimeout(0.01)
        self._mav = mavlink.MAVLink(_Out(self), srcSystem=system_id, srcComponent=1)
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self._fakes = fake_systems
        self._gcs_systems = gcs_systems
        self._rng = random.Random(seed)
        self._gcs: tuple[str, int] | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self.stored: dict[int, list[MissionItem]] = {0: [], 1: [], 2: []}
        self._upload: tuple[int, int, list[MissionItem]] | None = None  # type, count, items
        self._next_request = 0
        self._replies = 0
        self._flooding: Callable[[], None] | None = None
        self.datagrams_in = 0

    @property
    def url(self) -> str:
        """The connection string for :func:`uav_planner.mavlink.discovery.connect`."""
        return f"udpout:127.0.0.1:{self._sock.getsockname()[1]}"

    def start(self) -> HostilePeer:
        """Start answering in a thread."""
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop (bounded) and close the socket."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._sock.close()

    def __enter__(self) -> HostilePeer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # -- the wire ------------------------------------------------------------------------------

    def send_raw(self, buf: bytes) -> None:
        """Send one datagram to the ground station, once it is known."""
        if self._gcs is not None:
            with contextlib.suppress(OSError):
                self._sock.sendto(buf, self._gcs)

    def _reply(self, send: Callable[[], None]) -> None:
        """Send an answer, after a partial frame for two answers in three from a garbage peer.

        pymavlink's parser carries the partial frame over and fills it with the answer's bytes.
        """
        self._replies += 1
        if self.kind == "garbage" and self._replies % 3:
            # Short enough that the frame eats only the answer, not the datagrams after it.
            length = self._rng.randrange(2, 10)
            header = bytes([mavlink.PROTOCOL_MARKER_V2, length, 0, 0, 0, 1, 1, 0, 0, 0])
            self.send_raw(header + self._rng.randbytes(self._rng.randrange(0, 3)))
        send()

    def _junk_heartbeat(self) -> None:
        """A heartbeat from the vehicle's id that carries a signature made with a random key."""
        forger = mavlink.MAVLink(_Out(self), srcSystem=self._mav.srcSystem, srcComponent=1)
        forger.signing.secret_key = self._rng.randbytes(32)
        forger.signing.sign_outgoing = True
        forger.signing.link_id = 0
        forger.signing.timestamp = 1
        forger.heartbeat_send(
            mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4
        )

    def _beat(self) -> None:
        # The fakes first, so that a client taking the first heartbeat takes a fake.
        for system in self._fakes:
            fake = mavlink.MAVLink(_Out(self), srcSystem=system, srcComponent=1)
            fake.heartbeat_send(
                mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4
            )
        for system in self._gcs_systems:
            gcs = mavlink.MAVLink(_Out(self), srcSystem=system, srcComponent=190)
            gcs.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4)
        self._mav.heartbeat_send(
            mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4
        )

    def _run(self) -> None:
        next_beat = 0.0
        next_flood = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if self._gcs is not None and now >= next_beat:
                next_beat = now + 0.2
                self._beat()
            if self._flooding is not None and now >= next_flood:
                next_flood = now + 0.01
                self._flooding()
            try:
                data, addr = self._sock.recvfrom(4096)
            except (TimeoutError, OSError):
                continue
            self.datagrams_in += 1
            if self._gcs != addr:  # a new ground station (or a new connection): answer it
                self._gcs = addr
                if self.kind == "garbage":
                    self._junk_heartbeat()
                self._beat()
            for msg in self._parser.parse_buffer(data) or []:
                if msg.get_type() != "BAD_DATA":
                    self._handle(msg)

    # -- the protocol --------------------------------------------------------------------------

    def _request(self, seq: int, mt: int) -> None:
        self._reply(lambda: self._mav.mission_request_int_send(*self._gcs_ids, seq, mt))

    def _ack(self, result: int, mt: int) -> None:
        self._reply(lambda: self._mav.mission_ack_send(*self._gcs_ids, result, mt))

    _gcs_ids = (255, 190)

    def _handle(self, msg: Any) -> None:
        kind = msg.get_type()
        if getattr(msg, "target_system", self._mav.srcSystem) not in (0, self._mav.srcSystem):
            return
        if kind == "MISSION_COUNT":
            self._on_count(int(msg.count), int(msg.mission_type))
        elif kind == "MISSION_ITEM_INT":
            self._on_item(msg)
        elif kind == "MISSION_REQUEST_LIST":
            mt = int(msg.mission_type)
            if mt in self.stored:  # a type it does not hold goes unanswered
                self._on_request_list(mt)
        elif kind == "MISSION_REQUEST_INT":
            mt, seq = int(msg.mission_type), int(msg.seq)
            stored = self.stored.get(mt, [])
            if 0 <= seq < len(stored):
                self._on_request_item(stored, seq, mt)
        elif kind == "MISSION_CLEAR_ALL" and self.kind == "clear_liar":
            for mt in (0, 1, 2, 255):
                for target in (self._gcs_ids, (7, 190)):
                    self._reply(functools.partial(self._mav.mission_ack_send, *target, 0, mt))
        elif kind == "MISSION_CLEAR_ALL":
            self.stored[int(msg.mission_type)] = []
            self._ack(mavlink.MAV_MISSION_ACCEPTED, int(msg.mission_type))
        elif kind == "MISSION_ACK":
            self._flooding = None  # the ground station cancelled (or finished)
            self._upload = None

    @property
    def mav(self) -> Any:
        """The encoder."""
        return self._mav

    def _on_count(self, n: int, mt: int) -> None:
        self._upload = (mt, n, [])
        kind = self.kind
        if kind == "fence_refuser" and mt != 0:
            self._upload = None
            return
        if kind == "past_end":
            self._flooding = lambda: self._request(n + self._rng.randrange(0, 3), mt)
        elif kind == "ack_flood":
            self._flooding = lambda: self._ack(mavlink.MAV_MISSION_ACCEPTED, mt)
        elif kind == "same_item":
            self._flooding = lambda: self._request(0, mt)
        else:
            self._request(0, mt)

    def _on_item(self, msg: Any) -> None:
        up = self._upload
        if up is None or up[0] != int(msg.mission_type):
            return
        mt, n, items = up
        seq = int(msg.seq)
        if self.kind == "cycle":
            self._request((seq + 1) % n, mt)
            return
        if self.kind in ("past_end", "ack_flood", "same_item"):
            return
        if seq == len(items) - 1:  # our request was lost: the item before comes again
            self._request(len(items), mt)
            return
        if seq != len(items):
            return
        items.append(item_from_msg(msg))
        if len(items) < n:
            self._request(len(items), mt)
            return
        self.stored[mt] = items
        self._upload = None
        self._ack(mavlink.MAV_MISSION_ACCEPTED, mt)

    # -- downloads -----------------------------------------------------------------------------

    def _count(self, n: int, mt: int) -> None:
        self._reply(lambda: self._mav.mission_count_send(*self._gcs_ids, n, mt))

    def _on_request_list(self, mt: int) -> None:
        n = len(self.stored[mt])
        if self.kind == "dl_count_65535":
            n = 0xFFFF
        elif self.kind == "dl_count_flood":
            self._flooding = lambda: self._count(n, mt)
        self._count(n, mt)

    def _on_request_item(self, stored: list[MissionItem], seq: int, mt: int) -> None:
        kind, n = self.kind, len(stored)
        item, as_float = stored[seq], kind == "dl_float"
        if kind in ("dl_count_65535", "dl_count_flood"):
            return
        if kind == "dl_count_changes" and seq == 3:
            self._count(n + 2, mt)
            return
        flood = kind in ("dl_past_end", "dl_huge_seq", "dl_repeat", "dl_out_of_order")
        if kind == "dl_past_end":
            seq = n + seq
        elif kind == "dl_huge_seq":
            seq = 0xFFFF
        elif kind == "dl_repeat" and seq > 0:
            seq, item = 0, stored[0]
        elif kind in ("dl_out_of_order", "dl_out_of_order_once"):
            seq = (seq + 1) % n
            item = stored[seq]
        elif kind == "dl_other_type":
            item, flood = replace(item, mission_type=(mt + 1) % 3), True
        elif kind == "dl_inf" and seq == 2:
            item = replace(item, param1=math.inf)
        elif kind == "dl_nan_z" and seq == 2:
            item = replace(item, z=math.nan)

        def answer() -> None:
            self._reply(
                lambda: self._mav.send(item_message(item, seq, self._gcs_ids, as_float=as_float))
            )

        if flood:
            self._flooding = answer
        answer()
