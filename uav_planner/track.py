"""The track a mission's item list flies: its legs, and waypoints inserted into it.

A *leg* runs from one position the vehicle is at (home, or a positioned item: take-off,
waypoint, loiter, landing …) to the next one it flies to. Three kinds:

- ``"leg"``: to the next positioned item in the list;
- ``"rtl"``: from the last position to home, for a RETURN_TO_LAUNCH (the mission ends there);
- ``"jump"``: from the last position before a DO_JUMP to the first positioned item at or after
  its target.

DO and condition items are no legs: they stay where they are relative to the positioned items
around them. Waypoints inserted to reroute a leg go just before the item the leg ends at (after
the DO items that follow its start, so that a speed or camera change made there holds on the
detour), and every DO_JUMP target is renumbered so that a jump still lands on the same item.

A DO_JUMP's ``param1`` in :attr:`~uav_planner.mission.Mission.entries` is the 0-based index of
its target entry (:class:`~uav_planner.mission.Entry`); each reader and writer converts its
format's numbering to and from that.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

from .autopilots import PX4_MOST_REPEATS, firmware_conventions
from .mission import Entry, LatLon, Mission, MissionItem
from .vocabulary import Command, Frame


@dataclass(frozen=True)
class Leg:
    """One leg of a mission's track.

    Attributes
    ----------
    kind
        ``"leg"``, ``"rtl"`` or ``"jump"`` (see the module's text).
    start, end
        Indices into the mission's entries of the positioned items the leg starts and ends at;
        ``None`` is home.
    via
        The RETURN_TO_LAUNCH or DO_JUMP entry that makes the leg (``None`` for a plain leg).
    a, b
        Its ends ``(lat, lon)``, degrees.
    """

    kind: str
    start: int | None
    end: int | None
    via: int | None
    a: LatLon
    b: LatLon


def jump_target(entry: Entry, count: int) -> int | None:
    """The entry index a DO_JUMP entry jumps to, or None if it is no jump or lands outside."""
    item = entry.item
    if item.command != Command.DO_JUMP:
        return None
    target = item.param1
    if not (target == target and target == int(target)) or not 0 <= int(target) < count:
        return None
    return int(target)


def repeats_forever(item: MissionItem) -> bool:
    """Whether a DO_JUMP repeats forever: ArduPilot's repeat count -1 (PX4's largest, 65535).

    The items after such a jump are never reached in sequence, only by another jump (or by a
    landing sequence, DO_LAND_START, that an RTL starts).
    """
    return item.command == Command.DO_JUMP and (
        item.param2 == -1 or item.param2 >= PX4_MOST_REPEATS
    )


TAKEOFF_COMMANDS = frozenset({Command.NAV_TAKEOFF, Command.NAV_VTOL_TAKEOFF})
"""Take-offs. ArduPilot climbs (and a quadplane lifts off) where the vehicle is, whatever their
latitude and longitude (Copter's and Plane's ``do_takeoff``, QuadPlane's ``do_vtol_takeoff``);
PX4 flies on to a take-off's position once it has climbed."""


def legs(mission: Mission) -> list[Leg]:
    """Every leg ``mission``'s entries fly, in order (plain legs, the RTL, the jumps).

    The track starts at home. A take-off is a leg's end only where the mission's firmware flies
    to it (:data:`TAKEOFF_COMMANDS`, :func:`~uav_planner.autopilots.firmware_conventions`: PX4);
    a mission of any other (or no) firmware type climbs in place. Items after a
    RETURN_TO_LAUNCH are never flown: the list of legs ends there. After a DO_JUMP that repeats forever the next item is reached only by jumps:
    no plain leg leads into it.
    """
    entries = mission.entries
    out: list[Leg] = []
    start: int | None = None
    here: LatLon | None = mission.home
    in_place = firmware_conventions(mission.info.firmware_type).takeoff_in_place
    for i, entry in enumerate(entries):
        item = entry.item
        if in_place and item.command in TAKEOFF_COMMANDS:
            continue  # ArduPilot climbs where it is: the take-off's position is no leg's end
        if item.has_position:
            there = (item.lat, item.lon)
            if here is not None:
                out.append(Leg("leg", start, i, None, here, there))
            start, here = i, there
        elif item.command == Command.NAV_RETURN_TO_LAUNCH:
            if here is not None:
                out.append(Leg("rtl", start, None, i, here, mission.home))
            break
        elif (target := jump_target(entry, len(entries))) is not None:
            land = next(
                (k for k in range(target, len(entries)) if entries[k].item.has_position), None
            )
            if land is not None and land != start and here is not None:
                dest = entries[land].item
                out.append(Leg("jump", start, land, i, here, (dest.lat, dest.lon)))
            if repeats_forever(item):
                here = None
    return out


def new_indices(count: int, before: Mapping[int, Sequence[Entry]]) -> list[int]:
    """Where each of ``count`` entries goes when :func:`insert_entries` inserts ``before``."""
    out: list[int] = []
    shift = 0
    for i in range(count):
        shift += len(before.get(i, ()))
        out.append(i + shift)
    return out


def insert_entries(
    entries: Sequence[Entry], before: Mapping[int, Sequence[Entry]]
) -> tuple[Entry, ...]:
    """``entries`` with ``before[i]`` inserted just before entry ``i``, jumps renumbered.

    Parameters
    ----------
    entries
        A mission's entries.
    before
        Entries to insert, keyed by the index of the entry they go before (``len(entries)``:
        at the end). A DO_JUMP among them names its target by its index in ``entries`` too.

    Returns
    -------
    tuple of Entry
        The new list. Every DO_JUMP's target (``param1``) names the same entry of ``entries``
        as before, at its new index.
    """
    index = new_indices(len(entries), before)

    def moved(entry: Entry) -> Entry:
        target = jump_target(entry, len(entries))
        if target is None or index[target] == target:
            return entry
        return replace(entry, item=replace(entry.item, param1=float(index[target])))

    out: list[Entry] = []
    for i, entry in enumerate(entries):
        out.extend(moved(e) for e in before.get(i, ()))
        out.append(moved(entry))
    out.extend(moved(e) for e in before.get(len(entries), ()))
    return tuple(out)


def replace_run(
    entries: Sequence[Entry], start: int, stop: int, new: Sequence[Entry]
) -> tuple[Entry, ...]:
    """``entries`` with ``entries[start:stop]`` replaced by ``new``, jumps renumbered.

    A DO_JUMP to an entry after the run keeps its entry; one into the run lands on the run's
    first new entry (the run is one piece of the mission, as a survey is).
    """
    delta = len(new) - (stop - start)

    def moved(entry: Entry) -> Entry:
        target = jump_target(entry, len(entries))
        if target is None or target < start:
            return entry
        to = start if target < stop else target + delta
        return replace(entry, item=replace(entry.item, param1=float(to)))

    return (
        *(moved(e) for e in entries[:start]),
        *new,
        *(moved(e) for e in entries[stop:]),
    )


def jump_block(
    entries: tuple[Entry, ...], at: int, waypoints: list[Entry], forever: float
) -> tuple[Entry, ...]:
    """Reroute the DO_JUMP at ``at`` through ``waypoints``, leaving its last pass as it was.

    Just after the jump come: a DO_JUMP that repeats forever to the item after this block (what
    the vehicle reaches once the user's jump has run its repeats, as before), the detour's
    waypoints, and a DO_JUMP that repeats forever to the user's jump's own target. The user's
    jump then lands on the first waypoint of the detour: every pass it makes flies the detour,
    and the pass after it flies on as it did. A jump that repeats forever has no pass after it:
    its block is the detour and the jump back only.
    """
    jump = entries[at]
    target = int(jump.item.param1)
    back = Entry(MissionItem(Command.DO_JUMP, Frame.MISSION, param1=float(target), param2=forever))
    block = [*waypoints, back]
    if not repeats_forever(jump.item):  # a last pass, which flies on past the jump
        skip = Entry(
            MissionItem(Command.DO_JUMP, Frame.MISSION, param1=float(at + 1), param2=forever)
        )
        block.insert(0, skip)
    out = list(insert_entries(entries, {at + 1: block}))
    user = out[at]
    first = at + 1 + (len(block) - len(waypoints) - 1)
    out[at] = replace(user, item=replace(user.item, param1=float(first)))
    return tuple(out)


def insert_detours(
    entries: Sequence[Entry],
    before: Mapping[int, Sequence[Entry]],
    jumps: Sequence[tuple[int, Sequence[Entry]]],
    forever: float,
) -> tuple[Entry, ...]:
    """:func:`insert_entries` of ``before``, then each jump's waypoints (:func:`jump_block`).

    Parameters
    ----------
    entries, before
        As :func:`insert_entries` has them.
    jumps
        ``(index of a DO_JUMP in entries, the waypoints its back edge flies)``.
    forever
        The firmware's repeat count for "forever" (:func:`jump_block`).
    """
    out = insert_entries(entries, before)
    where = new_indices(len(entries), before)
    for via, waypoints in sorted(jumps, key=lambda d: -d[0]):
        out = jump_block(out, where[via], list(waypoints), forever)
    return out
