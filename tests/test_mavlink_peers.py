"""The bounded peer table of a listening UDP link: size, expiry, and no eviction of live peers."""

from __future__ import annotations

from uav_planner.mavlink.peers import PeerTable


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_200000_spoofed_addresses_keep_the_table_bounded() -> None:
    clock = _Clock()
    table = PeerTable(max_peers=16, expire_s=5.0, keep_s=1.0, clock=clock)
    gcs = ("127.0.0.1", 14550)
    table.heard(gcs)
    for i in range(200_000):
        clock.t = i * 5e-6  # 200 000 datagrams a second
        table.heard(("10.0.0.1", i % 65536 + 1 + i // 65536))
        if i % 20_000 == 0:
            table.heard(gcs)  # the real ground station keeps talking
    assert len(table) == 16 and gcs in table.addresses()
    assert table.refused > 190_000


def test_silent_peers_expire_but_the_last_one_stays() -> None:
    clock = _Clock()
    table = PeerTable(max_peers=4, expire_s=5.0, keep_s=1.0, clock=clock)
    for port in (1, 2, 3):
        table.heard(("127.0.0.1", port))
    clock.t = 3.0
    table.heard(("127.0.0.1", 3))
    clock.t = 6.0
    assert table.addresses() == [("127.0.0.1", 3)]
    clock.t = 100.0
    assert table.addresses() == [("127.0.0.1", 3)]


def test_a_full_table_replaces_its_least_recently_heard_quiet_peer() -> None:
    clock = _Clock()
    table = PeerTable(max_peers=2, expire_s=5.0, keep_s=1.0, clock=clock)
    table.heard(("127.0.0.1", 1))
    clock.t = 0.5
    table.heard(("127.0.0.1", 2))
    table.heard(("127.0.0.1", 3))  # both heard within keep_s: refused
    assert table.addresses() == [("127.0.0.1", 1), ("127.0.0.1", 2)]
    clock.t = 1.2
    table.heard(("127.0.0.1", 3))
    assert table.addresses() == [("127.0.0.1", 2), ("127.0.0.1", 3)]
