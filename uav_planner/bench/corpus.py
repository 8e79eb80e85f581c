"""Real users' missions as a test bed: zones laid across their legs, and what must hold after.

Used by ``benchmarks/real_corpus.py`` (the figures) and ``tests/test_real_missions.py`` (the
assertions) alike, so that both measure one thing:

- :func:`zones_across` adds square no-fly zones across a mission's longest legs, each clear of
  every position of the mission, so that a plan must reroute those legs;
- :func:`lost_items` lists what of the user's item list is not in the routed one, in order and
  unchanged (the documented changes aside: inserted waypoints, renumbered jumps);
- :func:`closest_approach` measures, independently of the planner's workspace and of the item
  check, how close any leg the routed items fly comes to a zone (a circle's edge included);
- :func:`evaluate` runs one file through all of it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from shapely.geometry import LineString, Point, Polygon

from ..geometry.frames import LocalFrame
from ..mission import Entry, GeoCircle, Mission, Ring
from ..track import jump_target, legs, replace_run
from ..vocabulary import Command

if TYPE_CHECKING:
    from ..planning.planners import Planner

MIN_LEG_M = 40.0
"""Legs shorter than this get no zone across them, metres."""
INSERTED_COMMANDS = frozenset({Command.NAV_WAYPOINT, Command.DO_JUMP})
"""What a route may insert: waypoints, and the DO_JUMPs of a jump's detour."""
MAX_SIDE_M = 120.0
"""The largest zone side, metres."""


def zones_across(mission: Mission, count: int = 2, *, spare_m: float = 2.0) -> Mission:
    """``mission`` with up to ``count`` square no-fly zones across its longest legs.

    Each square is centred on a leg's midpoint, its side a third of the leg (at most
    :data:`MAX_SIDE_M`), and shrunk until every position of the mission (home, each positioned
    item) lies at least ``clearance + spare_m`` metres from it, so that the mission stays
    valid. Legs shorter than :data:`MIN_LEG_M`, and zones that would shrink below a quarter of
    their side, are skipped.
    """
    frame = LocalFrame(*mission.frame_origin)
    points = [mission.home] + [
        (e.item.lat, e.item.lon) for e in mission.entries if e.item.has_position
    ]
    xy = frame.to_local(np.asarray(points, dtype=np.float64))
    keep = mission.clearance_m + spare_m
    plain = [leg for leg in legs(mission) if leg.kind == "leg"]
    ranked = sorted(
        plain,
        key=lambda leg: -float(np.hypot(*np.subtract(*frame.to_local(np.asarray([leg.b, leg.a]))))),
    )
    zones: list[Ring] = []
    placed: list[Polygon] = []
    for leg in ranked:
        if len(zones) >= count:
            break
        a, b = frame.to_local(np.asarray([leg.a, leg.b], dtype=np.float64))
        length = float(np.hypot(*(b - a)))
        if length < MIN_LEG_M:
            continue
        mid = (a + b) / 2
        side = min(length / 3, MAX_SIDE_M)
        square = None
        for half in np.linspace(side / 2, side / 8, 8):
            box = Polygon(
                [
                    mid + np.array([sx * half, sy * half])
                    for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))
                ]
            )
            gap = min(
                box.exterior.distance(Point(p)) if not box.covers(Point(p)) else -1.0 for p in xy
            )
            if gap >= keep and not any(box.distance(z) < keep for z in placed):
                square = box
                break
        if square is None:
            continue
        placed.append(square)
        ring = frame.to_geo(np.asarray(square.exterior.coords[:-1]))
        zones.append(tuple((float(la), float(lo)) for la, lo in ring))
    return replace(mission, no_fly=mission.no_fly + tuple(zones))


def lost_items(before: Mission, after: Mission, regenerated: Sequence[int] = ()) -> list[str]:
    """What of ``before``'s items ``after`` does not hold, in order and unchanged; ``[]`` if all.

    Every entry of ``before`` must appear in ``after`` in the same order with the same item
    (command, frame, position, altitude, the four params, autocontinue); a DO_JUMP may change
    its target number only if it still lands on the same item, or on a detour that ends there.
    Every other entry of ``after`` must be an inserted NAV_WAYPOINT or DO_JUMP (a jump's
    detour, :func:`~uav_planner.planning.missions.route_mission`).
    """
    problems: list[str] = []
    if regenerated:  # a survey planned anew: its items are replaced as one (documented)
        before = _without_groups(before, regenerated)
        after = _without_groups(after, regenerated)
    k = 0
    placed: dict[int, int] = {}
    for i, entry in enumerate(after.entries):
        if k < len(before.entries) and _same_entry(before.entries[k], entry):
            placed[k] = i
            k += 1
        elif entry.item.command not in INSERTED_COMMANDS:
            problems.append(f"output entry {i} ({entry.label or 'inserted'}) is no input item")
    if k < len(before.entries):
        problems.append(f"input item {before.entries[k].label or k} is missing from the output")
        return problems
    for k, entry in enumerate(before.entries):
        target = jump_target(entry, len(before.entries))
        if target is None:
            continue
        moved = jump_target(after.entries[placed[k]], len(after.entries))
        if moved is not None and moved != placed[target]:  # a detour: it must end in a jump there
            ends = next(
                (e for e in after.entries[moved:] if e.item.command == Command.DO_JUMP), None
            )
            moved = None if ends is None else jump_target(ends, len(after.entries))
        if moved != placed[target]:
            problems.append(f"the DO_JUMP {entry.label or k} no longer lands on its item")
    return problems


def _without_groups(mission: Mission, groups: Sequence[int]) -> Mission:
    """``mission`` without the entries of ``groups``, jumps renumbered (into them: to the next)."""
    out = mission.entries
    for group in sorted(set(groups), reverse=True):
        where = [k for k, e in enumerate(out) if e.group == group]
        if where:
            out = replace_run(out, where[0], where[-1] + 1, ())
    return replace(mission, entries=out)


def _same_entry(a: Entry, b: Entry) -> bool:
    ia, ib = a.item, b.item
    if ia.command == Command.DO_JUMP and ib.command == Command.DO_JUMP:
        ia = replace(ia, param1=0.0)
        ib = replace(ib, param1=0.0)
    fa = (
        ia.command,
        ia.frame,
        ia.x,
        ia.y,
        ia.z,
        ia.param1,
        ia.param2,
        ia.param3,
        ia.param4,
        ia.autocontinue,
    )
    fb = (
        ib.command,
        ib.frame,
        ib.x,
        ib.y,
        ib.z,
        ib.param1,
        ib.param2,
        ib.param3,
        ib.param4,
        ib.autocontinue,
    )
    return all(u == v or (u != u and v != v) for u, v in zip(fa, fb, strict=True))


def closest_approach(mission: Mission) -> float:
    """The least distance of any leg ``mission``'s items fly to any of its no-fly zones, metres.

    Measured with shapely on the items' 1e-7° positions, in a local frame at home as the
    autopilots fly their legs (straight in a local frame at home or the EKF's origin: over a leg
    of 11 km a frame 5 km away bends the same leg by about a metre); ``inf`` without zones. A leg inside a zone gives a negative value
    (minus how deep it goes, at least ``-0``).
    """
    pieces = [(leg.a, leg.b) for leg in legs(mission)]
    if not pieces or not (mission.no_fly or mission.no_fly_circles):
        return math.inf
    frame = LocalFrame(*mission.frame_origin)
    lines = [
        LineString(frame.to_local(np.asarray(ab, dtype=np.float64)))
        if ab[0] != ab[1]
        else Point(frame.point_to_local(ab[0]))
        for ab in pieces
    ]
    best = math.inf
    for ring in mission.no_fly:
        poly = Polygon(frame.to_local(np.asarray(ring, dtype=np.float64)))
        for line in lines:
            d = poly.distance(line)
            best = min(best, -0.0 if d == 0 and poly.intersects(line) else d)
    for circle in mission.no_fly_circles:
        best = min(best, _circle_gap(frame, circle, lines))
    return best


def _circle_gap(frame: LocalFrame, circle: GeoCircle, lines: list[LineString | Point]) -> float:
    centre = Point(frame.point_to_local(circle.center))
    return min(centre.distance(line) - circle.radius_m for line in lines)


@dataclass(frozen=True)
class FileOutcome:
    """What became of one real file (:func:`evaluate`).

    Attributes
    ----------
    status
        ``"fence"``/``"rally"`` (a fence or rally file, read as such), ``"refused"`` (one line
        says why), ``"unchanged"`` (a mission with nothing to avoid: written back as it was),
        ``"planned"`` (routed around the zones laid across its legs), ``"far"`` (read, but its
        items lie too far apart for zones: refused with them, exit 2).
    message
        The refusal's line, else ``""``.
    items
        The mission's item count (0 for other files).
    zones, rerouted, replanned
        Zones laid across its legs, legs rerouted round them, and surveys planned anew round
        them (their area met a zone).
    lost
        :func:`lost_items` of the routed mission (``[]``: none).
    gap_m
        :func:`closest_approach` of the routed mission, metres (``inf`` without zones).
    clearance_m
        The clearance planned with, metres.
    near
        Whether a waypoint of the user's lies within the clearance (kept, with a warning).
    seconds
        Wall time of the routing, seconds.
    """

    status: str
    message: str = ""
    items: int = 0
    zones: int = 0
    rerouted: int = 0
    replanned: int = 0
    lost: tuple[str, ...] = ()
    gap_m: float = math.inf
    clearance_m: float = 0.0
    near: bool = False
    seconds: float = 0.0


def evaluate(path: Path, planner: Planner, *, count: int = 2) -> FileOutcome:
    """Read ``path`` as a user's tool would, route it as it is, then around zones across it.

    A mission with no zone of its own must come back unchanged ("nothing to avoid"); with
    ``count`` zones laid across its longest legs (:func:`zones_across`) it is routed, and the
    outcome holds what must then hold: no item lost, no leg within the clearance.
    """
    from ..errors import MissionError, MissionFileError
    from ..io import read_item_file, read_mission
    from ..planning.missions import route_mission
    from ..vocabulary import MissionType

    try:
        mission = read_mission(path)
    except MissionFileError as e:
        try:
            alone = read_item_file(path)
        except MissionFileError:
            alone = None
        if alone is not None:
            return FileOutcome("fence" if alone[0] == MissionType.FENCE else "rally", str(e))
        return FileOutcome("refused", str(e))
    if not (mission.no_fly or mission.no_fly_circles or mission.fence or mission.fence_circles):
        plain = route_mission(mission, planner)
        if plain.mission.entries != mission.entries:
            return FileOutcome("changed", "nothing to avoid, but the items changed")
    crossed = None
    try:
        crossed = zones_across(mission, count)
        started = time.perf_counter()
        route = route_mission(crossed, planner)
        seconds = time.perf_counter() - started
    except MissionError as e:
        added = 0 if crossed is None else len(crossed.no_fly) - len(mission.no_fly)
        return FileOutcome("far", str(e), len(mission.entries), added)
    return FileOutcome(
        "planned",
        items=len(mission.entries),
        zones=len(crossed.no_fly) - len(mission.no_fly),
        rerouted=route.rerouted,
        replanned=len(route.regenerated),
        lost=tuple(lost_items(mission, route.mission, route.regenerated)),
        gap_m=closest_approach(route.mission),
        clearance_m=route.clearance_m,
        near=any("within the" in w for w in route.warnings),
        seconds=seconds,
    )
