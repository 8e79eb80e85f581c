"""The link the mission protocol runs on: a small protocol, pymavlink behind it, an in-memory pair.

The ground station's transfers (:mod:`.transfer`, :class:`~.client.Vehicle`,
:func:`~.discovery.connect_link`) need four things of a link, the :class:`Link` protocol: send a
message, receive the next one of some types within a bounded wait, tell the time, and close.
:class:`PymavlinkLink` puts a pymavlink connection (UDP, TCP, serial) behind it; a
:func:`memory_pair` joins two ends by two queues under one :class:`FakeClock`, so that a
:class:`~.client.Vehicle` talks to the simulated vehicle (:meth:`~uav_planner.sim.vehicle.SimVehicle.in_memory`)
with no socket, no thread and no sleep: whenever the ground station's end waits, the vehicle runs
(its ``idle`` hook), and time passes only while both sides wait.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Collection
from typing import Any, Protocol

from .wire import mavlink

TICK_S = 0.005
"""How far a wait on an in-memory link moves its clock when nothing is under way, seconds (the
simulated vehicle's loop turns about this often on a real link)."""
LATENCY_S = 0.001
"""How long a message takes from one end of an in-memory link to the other, seconds: time passes
during an exchange, as it does on a wire, so that "since" a moment means after it."""


class Link(Protocol):
    """What the mission-protocol client needs of a MAVLink link."""

    @property
    def source(self) -> tuple[int, int]:
        """The ``(system, component)`` this end sends as."""

    def send(self, msg: Any) -> None:
        """Pack ``msg`` (a ``MAVLink_*_message``) as MAVLink 2 with our ids and send it."""

    def recv(self, types: Collection[str] | None, timeout_s: float) -> Any | None:
        """The next message of ``types`` (None: any), or None once ``timeout_s`` seconds passed.

        With ``timeout_s`` ≤ 0, only what has already arrived. Other messages are dropped;
        frames that do not parse come as ``BAD_DATA`` when it is one of ``types``.
        """

    def clock(self) -> float:
        """The link's time, seconds (monotonic); the transfers' timers read it."""

    def close(self) -> None:
        """Close the link."""


class WireLink(Link, Protocol):
    """A :class:`Link` with its codec and its raw bytes: what the simulated vehicle needs.

    ``mav`` is the MAVLink 2 codec (``*_send`` methods, ``srcSystem``, ``file``); the vehicle
    sets the codec's ``file`` to its fault queue and hands what comes out to :meth:`write`.
    """

    @property
    def mav(self) -> Any:
        """The MAVLink 2 codec."""

    def write(self, buf: bytes) -> None:
        """Send packed bytes as they are."""


class PymavlinkLink:
    """A pymavlink connection (:func:`~.wire.open_link`) as a :class:`WireLink`.

    Parameters
    ----------
    connection
        The connection; kept as :attr:`connection` for what the protocol does not cover
        (signing set-up, the socket).
    """

    def __init__(self, connection: Any) -> None:
        self.connection = connection

    @property
    def mav(self) -> Any:
        """The connection's codec."""
        return self.connection.mav

    @property
    def source(self) -> tuple[int, int]:
        """The codec's ``(srcSystem, srcComponent)``."""
        return int(self.mav.srcSystem), int(self.mav.srcComponent)

    def send(self, msg: Any) -> None:
        """Send ``msg`` through the codec."""
        self.mav.send(msg)

    def write(self, buf: bytes) -> None:
        """Write ``buf`` to the connection."""
        self.connection.write(buf)

    def recv(self, types: Collection[str] | None, timeout_s: float) -> Any | None:
        """The connection's ``recv_match``, blocking at most ``timeout_s`` seconds."""
        kinds = None if types is None else list(types)
        if timeout_s <= 0:
            return self.connection.recv_match(type=kinds, blocking=False)
        return self.connection.recv_match(type=kinds, blocking=True, timeout=timeout_s)

    def clock(self) -> float:
        """``time.monotonic()``."""
        return time.monotonic()

    def close(self) -> None:
        """Close the connection."""
        self.connection.close()


class FakeClock:
    """Time that passes only when moved: the clock of an in-memory pair, seconds.

    Parameters
    ----------
    start_s
        The time it starts at, seconds.
    """

    def __init__(self, start_s: float = 0.0) -> None:
        self.now_s = start_s

    def __call__(self) -> float:
        """The time now, seconds."""
        return self.now_s

    def advance(self, seconds: float) -> None:
        """Move the time on by ``seconds`` (≥ 0)."""
        if not seconds >= 0:
            raise ValueError(f"time only moves on: advance by {seconds} s")
        self.now_s += seconds


class MemoryLink:
    """One end of an in-memory link (:func:`memory_pair`): a :class:`WireLink` on two queues.

    What one end sends is packed by its own MAVLink 2 codec (ids, sequence numbers) and parsed
    by the other's, as on a wire, :data:`LATENCY_S` later. A wait with nothing to take runs
    :attr:`idle` (the peer's turn) and then moves the shared clock on to the next arrival either
    way, or by :data:`TICK_S` if none is under way, up to the wait's end.

    Attributes
    ----------
    idle
        Called while this end waits for a message that has not come (the peer's step), or None.
    """

    def __init__(
        self,
        clock: FakeClock,
        inbox: deque[tuple[float, bytes]],
        outbox: deque[tuple[float, bytes]],
        source: tuple[int, int],
    ) -> None:
        self._clock = clock
        self._inbox = inbox
        self._outbox = outbox
        self._parsed: deque[Any] = deque()
        self._closed = False
        self.idle: Callable[[], None] | None = None
        self._mav = mavlink.MAVLink(self, srcSystem=source[0], srcComponent=source[1])
        self._mav.robust_parsing = True

    @property
    def mav(self) -> Any:
        """The codec of this end."""
        return self._mav

    @property
    def source(self) -> tuple[int, int]:
        """The codec's ``(srcSystem, srcComponent)``."""
        return int(self._mav.srcSystem), int(self._mav.srcComponent)

    def send(self, msg: Any) -> None:
        """Pack ``msg`` and put it on the way to the other end."""
        self._mav.send(msg)

    def write(self, buf: bytes) -> None:
        """Put packed bytes on the way to the other end."""
        if not self._closed:
            self._outbox.append((self._clock() + LATENCY_S, bytes(buf)))

    def recv(self, types: Collection[str] | None, timeout_s: float) -> Any | None:
        """As :meth:`Link.recv`; the wait runs :attr:`idle` and moves the clock on."""
        end = self._clock() + max(0.0, timeout_s)
        while True:
            msg = self._take(types)
            if msg is None and self.idle is not None:
                self.idle()
                msg = self._take(types)
            if msg is not None:
                return msg
            now = self._clock()
            if now >= end:
                return None
            under_way = [q[0][0] for q in (self._inbox, self._outbox) if q]
            self._clock.advance(max(0.0, min(TICK_S, end - now, *(at - now for at in under_way))))

    def clock(self) -> float:
        """The pair's :class:`FakeClock`, seconds."""
        return self._clock()

    def close(self) -> None:
        """Stop sending and receiving; what has not been taken is dropped."""
        self._closed = True
        self._inbox.clear()

    def _take(self, types: Collection[str] | None) -> Any | None:
        """The first message of ``types`` that has arrived; those before it are dropped."""
        while True:
            while self._parsed:
                msg = self._parsed.popleft()
                if types is None or msg.get_type() in types:
                    return msg
            if self._closed or not self._inbox or self._inbox[0][0] > self._clock():
                return None
            self._parsed.extend(self._mav.parse_buffer(self._inbox.popleft()[1]) or ())


def memory_pair(
    a: tuple[int, int], b: tuple[int, int], clock: FakeClock | None = None
) -> tuple[MemoryLink, MemoryLink]:
    """Two ends of an in-memory link, sending as ``a`` and ``b`` ``(system, component)``.

    Parameters
    ----------
    a, b
        The MAVLink ids of each end.
    clock
        Their shared clock (default: a new :class:`FakeClock` at 0 s).

    Returns
    -------
    tuple of MemoryLink
        The ends: what one writes, the other receives.
    """
    shared = clock or FakeClock()
    a_to_b: deque[tuple[float, bytes]] = deque()
    b_to_a: deque[tuple[float, bytes]] = deque()
    return MemoryLink(shared, b_to_a, a_to_b, a), MemoryLink(shared, a_to_b, b_to_a, b)
