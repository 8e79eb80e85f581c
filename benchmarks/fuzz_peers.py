"""Fuzz sweep of the MAVLink client against hostile vehicles, outside CI.

Seeded peers answer the client's upload or download with a random mix of plausible and garbage
MAVLink, and the client must end every transfer within its overall timeout.

    python benchmarks/fuzz_peers.py [--seed 15] [--runs 300] [--step 0.1] [--retries 2]

Each run starts a peer (pymavlink on a 127.0.0.1 UDP socket, system 1) that beats honestly, holds
a mission, and follows the mission protocol except that, with a per-run hostility ``p`` drawn
from 0 to 0.7, each answer is dropped, repeated, or replaced or joined by a random message of
the mission protocol (MISSION_COUNT, MISSION_ITEM_INT, MISSION_ITEM, MISSION_REQUEST[_INT],
MISSION_ACK, MISSION_CURRENT, heartbeats of other systems) with random fields (sequence numbers
past the end or 65535, other mission types, NaN and infinite floats, int32 extremes, other
targets), partial frames and junk bytes; it also talks unasked. The client connects with a short
step timeout and either uploads 1 to 12 items with ``verify=True`` or downloads, under a random
``timeout_s`` of 0.5 to 4 s.

Counts: a success returns (an upload's success is also checked against what the peer holds: a
"false success" is one it does not hold); a typed error is a :class:`MavlinkError`; an overrun
ends later than ``timeout_s`` + 0.5 s (a harness alarm ends a run at ``timeout_s`` + 10 s); a
crash is any other exception. Exit status 1 if there was any overrun, crash or false success.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import random
import socket
import sys
import threading
import time
import traceback
from collections import Counter
from collections.abc import Callable
from typing import Any

from time_limit import Hung, time_limit

from uav_planner.errors import MavlinkError
from uav_planner.mavlink.discovery import connect
from uav_planner.mavlink.wire import item_differences, item_from_msg, item_message, mavlink
from uav_planner.mission import MissionItem
from uav_planner.vocabulary import Command, Frame

OVERRUN_S = 0.5
"""A run that ends later than its timeout by more than this is an overrun, seconds."""
GCS = (255, 190)
FLOATS = (math.nan, math.inf, -math.inf, 3.4e38, -3.4e38, 0.0, 1e-30, 123.5)


class _Out:
    """pymavlink's output file: one datagram per frame, to the ground station."""

    def __init__(self, peer: FuzzPeer) -> None:
        self._peer = peer

    def write(self, buf: bytes) -> None:
        self._peer.send_raw(bytes(buf))


def _items(rng: random.Random, n: int, mt: int = 0) -> list[MissionItem]:
    lat, lon = 473977420, 85455940
    return [
        MissionItem(
            command=Command.NAV_WAYPOINT,
            frame=Frame.GLOBAL_RELATIVE_ALT_INT,
            x=lat + rng.randrange(-(10**5), 10**5),
            y=lon + rng.randrange(-(10**5), 10**5),
            z=rng.uniform(10, 100),
            param1=rng.choice([0.0, math.nan, 2.5]),
            mission_type=mt,
        )
        for _ in range(n)
    ]


class FuzzPeer:
    """A vehicle that follows the mission protocol, except where its dice say otherwise.

    Parameters
    ----------
    seed
        Seed of every random choice.
    p
        Hostility: the chance that an answer is tampered with, and of unasked chatter.
    stored
        The mission it holds at first.
    """

    def __init__(self, seed: int, p: float, stored: list[MissionItem]) -> None:
        self.rng = random.Random(seed)
        self.p = p
        self.stored: dict[int, list[MissionItem]] = {0: stored, 1: [], 2: []}
        self.upload: tuple[int, int, list[MissionItem]] | None = None
        self.errors: list[str] = []  # exceptions in the peer's own thread
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self._sock.settimeout(0.005)
        self._mav = mavlink.MAVLink(_Out(self), srcSystem=1, srcComponent=1)
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self._gcs: tuple[str, int] | None = None
        self._talking = False  # unasked chatter starts with the first mission message
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    @property
    def url(self) -> str:
        """The client's connection string."""
        return f"udpout:127.0.0.1:{self._sock.getsockname()[1]}"

    @property
    def mav(self) -> Any:
        """The encoder."""
        return self._mav

    def __enter__(self) -> FuzzPeer:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._sock.close()

    def send_raw(self, buf: bytes) -> None:
        """Send one datagram to the ground station, once it is known."""
        if self._gcs is not None:
            with contextlib.suppress(OSError):
                self._sock.sendto(buf, self._gcs)

    def _run(self) -> None:
        next_beat = 0.0
        while not self._stop.is_set():
            try:
                next_beat = self._step(next_beat)
            except Exception:  # counted, so that a broken peer shows
                self.errors.append(traceback.format_exc(limit=3))

    def _step(self, next_beat: float) -> float:
        now = time.monotonic()
        if self._gcs is not None and now >= next_beat:
            self._mav.heartbeat_send(
                mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4
            )
            next_beat = now + 0.2
        if self._talking and self.rng.random() < self.p * 0.3:
            self._random_message(self.rng.choice((0, 1, 2)))
        try:
            data, addr = self._sock.recvfrom(4096)
        except (TimeoutError, OSError):
            return next_beat
        self._gcs = addr
        for msg in self._parser.parse_buffer(data) or []:
            if msg.get_type() != "BAD_DATA":
                self._handle(msg)
        return next_beat

    # -- answers ---------------------------------------------------------------------------

    def _answer(self, send: Callable[[], None], mt: int) -> None:
        """Send an honest answer, unless the dice drop, repeat, replace or bury it."""
        self._talking = True
        rng = self.rng
        if rng.random() < self.p:
            roll = rng.random()
            if roll < 0.25:
                return  # dropped
            if roll < 0.5:
                self._random_message(mt)
                return  # replaced
            if roll < 0.7:
                self._junk()
            else:
                for _ in range(rng.randrange(1, 4)):
                    self._random_message(mt)
            for _ in range(rng.randrange(1, 3)):
                send()  # repeated
            return
        send()

    def _handle(self, msg: Any) -> None:
        kind = msg.get_type()
        mt = int(getattr(msg, "mission_type", 0))
        if kind == "MISSION_COUNT":
            n = int(msg.count)
            self.upload = (mt, n, [])
            self._answer(lambda: self._mav.mission_request_int_send(*GCS, 0, mt), mt)
        elif kind == "MISSION_ITEM_INT":
            self._on_item(msg, mt)
        elif kind == "MISSION_REQUEST_LIST":
            n = len(self.stored.get(mt, []))
            self._answer(lambda: self._mav.mission_count_send(*GCS, n, mt), mt)
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            stored, seq = self.stored.get(mt, []), int(msg.seq)
            if 0 <= seq < len(stored):
                as_float = self.rng.random() < 0.2
                self._answer(
                    lambda: self._mav.send(item_message(stored[seq], seq, GCS, as_float=as_float)),
                    mt,
                )
        elif kind == "MISSION_CLEAR_ALL":
            self.stored[mt] = []
            self._answer(lambda: self._mav.mission_ack_send(*GCS, 0, mt), mt)

    def _on_item(self, msg: Any, mt: int) -> None:
        up = self.upload
        if up is None or up[0] != mt:
            return
        _, n, items = up
        seq = int(msg.seq)
        if seq == len(items) - 1:
            self._answer(lambda: self._mav.mission_request_int_send(*GCS, len(items), mt), mt)
            return
        if seq != len(items):
            return
        items.append(item_from_msg(msg))
        if len(items) < n:
            self._answer(lambda: self._mav.mission_request_int_send(*GCS, len(items), mt), mt)
            return
        self.stored[mt] = items
        self.upload = None
        self._answer(lambda: self._mav.mission_ack_send(*GCS, 0, mt), mt)

    # -- hostility -------------------------------------------------------------------------

    def _junk(self) -> None:
        rng = self.rng
        if rng.random() < 0.5:
            length = rng.randrange(0, 40)
            header = bytes([mavlink.PROTOCOL_MARKER_V2, length, 0, 0, 0, 1, 1, 0, 0, 0])
            self.send_raw(header + rng.randbytes(rng.randrange(0, 12)))
        else:
            self.send_raw(rng.randbytes(rng.randrange(1, 300)))

    def _seq(self) -> int:
        n = len(self.stored.get(0, [])) or 1
        return self.rng.choice((0, 1, n - 1, n, n + 1, 0xFFFF, self.rng.randrange(0, 0x10000)))

    def _mt(self, mt: int) -> int:
        return self.rng.choice((mt, mt, mt, 0, 1, 2, 255))

    def _random_message(self, mt: int) -> None:
        """One random message of the mission protocol, with random fields."""
        rng, mav = self.rng, self._mav
        target = rng.choice((GCS, GCS, GCS, (0, 0), (7, 1)))
        kind = rng.randrange(8)
        if kind == 0:
            count = rng.choice((0, 1, 5, 0xFFFF, rng.randrange(0, 0x10000)))
            mav.mission_count_send(*target, count, self._mt(mt))
        elif kind in (1, 2):
            f = [rng.choice(FLOATS) if rng.random() < 0.3 else rng.uniform(-1e3, 1e3)]
            floats = [*f, *(rng.choice(FLOATS) if rng.random() < 0.2 else 1.0 for _ in range(4))]
            x: float
            y: float
            if kind == 1:
                send = mav.mission_item_int_send
                x, y = (rng.choice((0, 2**31 - 1, -(2**31), 473977420)) for _ in range(2))
            else:  # the float MISSION_ITEM: x/y float degrees
                send = mav.mission_item_send
                x, y = (rng.choice((*FLOATS, 47.397742, 1e9)) for _ in range(2))
            frame = rng.choice((Frame.GLOBAL_RELATIVE_ALT_INT, 0, 3, 1, 255))
            command = rng.choice((Command.NAV_WAYPOINT, 0, 0xFFFF, 21))
            p1, p2, p3, p4, z = floats
            send(*target, self._seq(), frame, command, 0, 1, p1, p2, p3, p4, x, y, z, self._mt(mt))
        elif kind == 3:
            mav.mission_request_int_send(*target, self._seq(), self._mt(mt))
        elif kind == 4:
            mav.mission_request_send(*target, self._seq(), self._mt(mt))
        elif kind == 5:
            result = rng.choice((0, 0, 0, 1, 4, 15, 255))
            mav.mission_ack_send(*target, result, self._mt(mt))
        elif kind == 6:
            mav.mission_current_send(self._seq())
        else:
            other = mavlink.MAVLink(_Out(self), srcSystem=rng.randrange(2, 255), srcComponent=1)
            other.heartbeat_send(mavlink.MAV_TYPE_QUADROTOR, 3, 0, 0, 4)


def one_run(seed: int, step_s: float, retries: int) -> tuple[str, str]:
    """One seeded run: its outcome (a key of the counts) and a line about it."""
    rng = random.Random(seed)
    p = rng.uniform(0.0, 0.7)
    upload = rng.random() < 0.5
    timeout_s = rng.uniform(0.5, 4.0)
    items = _items(rng, rng.randrange(1, 13))
    held = [] if upload else _items(rng, rng.randrange(0, 13))
    what = f"seed {seed}: {'upload' if upload else 'download'} p={p:.2f} timeout {timeout_s:.2f} s"
    with FuzzPeer(seed, p, held) as peer:
        with connect(peer.url, timeout_s=3, step_timeout_s=step_s, retries=retries,
                     target_system=1) as vehicle:  # fmt: skip
            start = time.monotonic()
            try:
                with time_limit(timeout_s + 10.0):
                    if upload:
                        vehicle.upload(items, verify=True, timeout_s=timeout_s)
                    else:
                        vehicle.download(timeout_s=timeout_s)
                outcome, detail = "successes", "ok"
            except MavlinkError as e:
                outcome, detail = "typed errors", str(e)
            except Hung:
                outcome, detail = "overruns", "hung past the alarm"
            except Exception:  # that is what is counted
                outcome, detail = "crashes", traceback.format_exc()
            took = time.monotonic() - start
        if outcome == "successes" and upload and _differs(peer.stored[0], items):
            outcome, detail = "false successes", "the peer holds other items"
        if outcome in ("successes", "typed errors") and took > timeout_s + OVERRUN_S:
            outcome = "overruns"
        if peer.errors:
            outcome, detail = "peer errors", peer.errors[0]
    return outcome, f"{what}: {took:.2f} s: {detail}"


def _differs(a: list[MissionItem], b: list[MissionItem]) -> bool:
    return len(a) != len(b) or any(item_differences(x, y) for x, y in zip(a, b, strict=True))


def main(argv: list[str] | None = None) -> int:
    """Run the sweep; print the counts and every bad run."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=15)
    parser.add_argument("--runs", type=int, default=300)
    parser.add_argument("--step", type=float, default=0.1, help="step timeout, seconds")
    parser.add_argument("--retries", type=int, default=2)
    parser.add_argument("--verbose", action="store_true", help="print every run")
    args = parser.parse_args(argv)
    counts: Counter[str] = Counter()
    overtime: list[float] = []
    start = time.monotonic()
    for i in range(args.runs):
        outcome, line = one_run(args.seed * 100_000 + i, args.step, args.retries)
        counts[outcome] += 1
        if args.verbose or outcome not in ("successes", "typed errors"):
            print(line, flush=True)
        overtime.append(float(line.split(": ")[2].split()[0]))
    keys = ("successes", "typed errors", "overruns", "crashes", "false successes", "peer errors")
    print(
        f"runs {args.runs}: "
        + ", ".join(f"{k} {counts[k]}" for k in keys)
        + f"; longest run {max(overtime, default=0):.2f} s; {time.monotonic() - start:.0f} s"
    )
    bad = counts["overruns"] + counts["crashes"] + counts["false successes"] + counts["peer errors"]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
