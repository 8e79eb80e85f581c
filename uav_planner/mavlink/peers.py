"""A bounded table of the ground stations a listening (``udpin``) UDP link answers.

pymavlink's ``udpin`` link remembers every source address it ever heard and sends each packet to
all of them, so datagrams from spoofed addresses make it send everything to every address ever
seen, without bound. :func:`bound_udp_peers` replaces that link's receive and send with a table of
at most ``max_peers`` addresses, ordered by when each was last heard; pymavlink itself is not
changed.
"""

from __future__ import annotations

import errno
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

from pymavlink import mavutil

Address = tuple[str, int]


class PeerTable:
    """The most recently heard peer addresses, at most ``max_peers``, each dropped after silence.

    A new address takes the place of the least recently heard peer when the table is full, but
    not of a peer heard within ``keep_s``: a flood of new addresses cannot push out a ground
    station that is talking. The last peer left is kept however long it is silent, as pymavlink
    keeps its last client.

    Parameters
    ----------
    max_peers
        Most addresses held (at least 1).
    expire_s
        A peer silent this long is forgotten, seconds.
    keep_s
        A peer heard within this long is never replaced by a new address, seconds.
    clock
        The time source, seconds (monotonic).
    """

    def __init__(
        self,
        max_peers: int = 64,
        expire_s: float = 5.0,
        keep_s: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if max_peers < 1:
            raise ValueError(f"max_peers must be at least 1, got {max_peers}")
        self.max_peers = max_peers
        self.expire_s = expire_s
        self.keep_s = keep_s
        self._clock = clock
        self._heard: OrderedDict[Address, float] = OrderedDict()
        self.refused = 0
        """Datagrams from new addresses not taken because the table was full of live peers."""

    def __len__(self) -> int:
        return len(self._heard)

    def heard(self, address: Address) -> None:
        """Note a datagram from ``address``."""
        now = self._clock()
        if address in self._heard:
            self._heard[address] = now
            self._heard.move_to_end(address)
            return
        self._expire(now)
        if len(self._heard) >= self.max_peers:
            oldest, last = next(iter(self._heard.items()))
            if now - last < self.keep_s:
                self.refused += 1
                return
            del self._heard[oldest]
        self._heard[address] = now

    def addresses(self) -> list[Address]:
        """The peers to send to, least recently heard first."""
        self._expire(self._clock())
        return list(self._heard)

    def _expire(self, now: float) -> None:
        while len(self._heard) > 1:
            address, last = next(iter(self._heard.items()))
            if now - last <= self.expire_s:
                return
            del self._heard[address]


def bound_udp_peers(link: Any, table: PeerTable) -> PeerTable:
    """Make a pymavlink ``udpin`` link send to the peers in ``table`` instead of every address seen.

    Parameters
    ----------
    link
        A ``mavutil.mavudp`` link that listens (``udpin:``); other links are left as they are.
    table
        The peer table; every datagram received updates it.

    Returns
    -------
    PeerTable
        ``table``.
    """
    if not (isinstance(link, mavutil.mavudp) and link.udp_server):
        return table

    def recv(n: int | None = None) -> bytes | str:
        try:
            data, address = link.port.recvfrom(mavutil.UDP_MAX_PACKET_LEN)
        except OSError as e:
            if e.errno in (errno.EAGAIN, errno.EWOULDBLOCK, errno.ECONNREFUSED):
                return ""  # what pymavlink's recv returns when nothing came
            raise
        table.heard(address)
        return bytes(data)

    def write(buf: bytes) -> None:
        for address in table.addresses():
            try:
                link.port.sendto(buf, address)
            except OSError:  # a peer that went away (ICMP refused) or a full buffer: UDP loses it
                continue

    link.recv = recv
    link.write = write
    return table
