"""The last check before mission items leave the program (DESIGN.md, safety invariant).

Every item list that is written, uploaded or sent in flight, by the CLI, the Python API, the
replanner and the MAVProxy module alike, goes through :func:`check_items`: every leg the items
fly lies inside the geofence and outside every exclusion zone, with the clearance to spare. It
takes the items as they will fly (WGS84, rounded to 1e-7°) and projects them and the zones
itself, in a frame of its own, so that no error of the planner's frame carries through.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Point

from ..errors import MissionError, PlanningError
from ..items import fence_items, is_home_item, wire_items
from ..mission import (
    Entry,
    Flavour,
    GeoCircle,
    GeoZone,
    LatLon,
    Mission,
    MissionInfo,
    MissionItem,
    Ring,
    deg_e7,
)
from ..track import Leg, legs
from ..vocabulary import Autopilot, Command, Frame
from .frames import FRAME_RANGE_M, MAX_DISTANCE_M, LocalFrame
from .workspace import RouteError, Workspace


def fence_zones(
    fence: Sequence[MissionItem],
) -> tuple[list[Ring], list[Ring], list[GeoCircle], list[GeoCircle]]:
    """Inclusion rings, exclusion rings, inclusion circles and exclusion circles of FENCE items.

    Raises
    ------
    MissionError
        A polygon's vertices do not come in a run of ``param1`` items of one command, or a
        circle's radius is not in (0, :data:`~.frames.MAX_DISTANCE_M`] metres.
    """
    rings: dict[int, list[Ring]] = {
        Command.NAV_FENCE_POLYGON_VERTEX_INCLUSION: [],
        Command.NAV_FENCE_POLYGON_VERTEX_EXCLUSION: [],
    }
    circles: dict[int, list[GeoCircle]] = {
        Command.NAV_FENCE_CIRCLE_INCLUSION: [],
        Command.NAV_FENCE_CIRCLE_EXCLUSION: [],
    }
    k = 0
    while k < len(fence):
        item = fence[k]
        if item.command in rings:
            count = item.param1  # a float on the wire: NaN, ±inf or 3.5 are no count
            n = int(count) if math.isfinite(count) and count == int(count) else -1
            run = fence[k : k + n] if n > 0 else []
            if n < 3 or len(run) < n or any(v.command != item.command for v in run):
                raise MissionError(
                    f"fence item {k}",
                    f"a polygon of {count:g} vertices needs that many vertex items of command "
                    f"{item.command} in a row",
                )
            rings[item.command].append(tuple((v.lat, v.lon) for v in run))
            k += n
            continue
        if item.command in circles:
            if not 0 < item.param1 <= MAX_DISTANCE_M:  # NaN too: a hostile vehicle's radius
                raise MissionError(
                    f"fence item {k}",
                    f"a circle needs a radius in (0, {MAX_DISTANCE_M:g}] m, got {item.param1:g}",
                )
            circles[item.command].append(GeoCircle((item.lat, item.lon), item.param1))
        k += 1
    return (
        rings[Command.NAV_FENCE_POLYGON_VERTEX_INCLUSION],
        rings[Command.NAV_FENCE_POLYGON_VERTEX_EXCLUSION],
        circles[Command.NAV_FENCE_CIRCLE_INCLUSION],
        circles[Command.NAV_FENCE_CIRCLE_EXCLUSION],
    )


def item_legs(
    items: Sequence[MissionItem],
    *,
    start: LatLon | None = None,
    current: int = 0,
    home_first: bool | None = None,
    autopilot: int | None = None,
) -> list[Leg]:
    """The legs ``items`` fly, as :func:`uav_planner.track.legs` finds them.

    Parameters
    ----------
    items
        Mission items as the vehicle takes them: sequence numbers are list positions, and a
        DO_JUMP's ``param1`` is its target's sequence number.
    start, current
        Where the vehicle is, ``(lat, lon)`` degrees, and the item it flies to from there: the
        legs are then those still to fly (from ``start`` to the first positioned item from
        ``current`` on, the legs after it, and the legs a jump from there flies again).
    home_first
        Whether ``items[0]`` is ArduPilot's home item (None: whether it looks like one,
        :func:`~uav_planner.items.is_home_item`). Without one, home is the first positioned item.
    autopilot
        The MAV_AUTOPILOT whose take-off the items fly (:data:`uav_planner.track.TAKEOFF_COMMANDS`:
        PX4 flies to a take-off's position, ArduPilot climbs in place); default: ArduPilot's
        with a home item, else PX4's.

    Returns
    -------
    list of Leg
        Their ``start``/``end``/``via`` are sequence numbers in ``items``.
    """
    if not items:
        return []
    if home_first is None:
        home_first = bool(is_home_item(items[0]) and items[0].has_position)
    offset = 1 if home_first else 0
    home_item = items[0] if home_first else next((it for it in items if it.has_position), None)
    if home_item is None or not home_item.has_position:
        return []
    entries = tuple(
        Entry(replace(it, param1=it.param1 - offset) if it.command == Command.DO_JUMP else it)
        for it in items[offset:]
    )
    home = (home_item.lat, home_item.lon)
    firmware = (
        autopilot
        if autopilot is not None
        else (Autopilot.ARDUPILOTMEGA if home_first else Autopilot.PX4)
    )
    found = legs(
        Mission("track", home, home, entries=entries, info=MissionInfo(firmware_type=firmware))
    )

    def seq(i: int | None) -> int | None:
        return None if i is None else i + offset

    out = [
        Leg(leg.kind, seq(leg.start), seq(leg.end), seq(leg.via), leg.a, leg.b)
        for leg in found
        if home_first or leg.start is not None or leg.a != leg.b  # home is that first item
    ]
    if start is None and current == 0:
        return out
    first = next((k for k in range(current, len(items)) if items[k].has_position), None)
    if first is None:
        rtl = next((leg for leg in out if leg.kind == "rtl"), None)
        if rtl is None or start is None:
            return [] if rtl is None else [rtl]
        return [replace(rtl, start=None, a=(float(start[0]), float(start[1])))]
    low = first
    while True:  # a jump still to come may fly earlier legs again
        again = [
            leg.end
            for leg in out
            if leg.kind == "jump" and leg.via is not None and leg.via >= low and leg.end is not None
        ]
        lower = min([low, *again])
        if lower == low:
            break
        low = lower
    target = items[first]
    ahead = []
    if start is not None:
        here = (float(start[0]), float(start[1]))
        ahead.append(Leg("leg", None, first, None, here, (target.lat, target.lon)))
    for leg in out:
        if leg.kind == "jump":
            if leg.via is not None and leg.via >= low:
                ahead.append(leg)
        elif leg.start is not None and leg.start >= low:
            ahead.append(leg)
    return ahead


def route_track(
    items: Sequence[MissionItem], *, start: LatLon | None = None, current: int = 0
) -> NDArray[np.float64]:
    """The horizontal track ``(N, 2)`` (lat, lon degrees) of :func:`item_legs`, end to end.

    Each leg's ends in turn (a leg that does not start where the last one ended adds its own
    start): a line near which the zones that matter lie (fence fitting), not a flight log.
    """
    track: list[LatLon] = []
    for leg in item_legs(items, start=start, current=current):
        if not track or track[-1] != leg.a:
            track.append(leg.a)
        track.append(leg.b)
    return np.array(track, dtype=np.float64).reshape(-1, 2)


def check_items(
    items: Sequence[MissionItem],
    fence: Sequence[MissionItem],
    *,
    zones: Sequence[GeoZone] = (),
    clearance_m: float = 0.0,
    start: LatLon | None = None,
    current: int = 0,
    consequence: str = "nothing was uploaded",
    near_items: bool = False,
    home_first: bool | None = None,
    autopilot: int | None = None,
) -> None:
    """Raise unless every leg ``items`` fly stays inside ``fence`` and out of ``zones``.

    Inside means in the fence items' inclusion zones and outside their exclusion zones and
    ``zones``, with ``clearance_m`` metres to spare. The legs are those of :func:`route_track`:
    from ``start`` (the vehicle's position, for a mission changed in flight) through each
    positioned item from ``current`` on (all of them from the ground: take-off, waypoints,
    landing), and home again for an RTL. Nothing to check without positions, or without fence
    items and zones.

    The zones become a workspace in a local frame at home (the first positioned item), the
    track is projected from WGS84 into it, and its route checker decides
    (:meth:`~uav_planner.geometry.workspace.Workspace.check_route`).

    Parameters
    ----------
    items
        Mission items as they will fly (positions in degrees·1e7).
    fence
        FENCE items (:func:`~uav_planner.items.fence_items`, or as a vehicle reported them).
    zones
        More exclusion zones in WGS84 (a ring of ``(lat, lon)`` degrees, or a circle).
    clearance_m
        Distance kept from every zone and from the fence's edge, metres.
    start, current
        Where the vehicle is, ``(lat, lon)`` degrees, and the item it flies to from there.
    consequence
        The end of the error's line (what did not happen).
    home_first, autopilot
        Whether ``items[0]`` is ArduPilot's home item, and whose take-offs (:func:`item_legs`).
    near_items
        A user's mission (:func:`~uav_planner.planning.missions.route_mission`) may keep a
        waypoint within the clearance (outside every zone): then the clearance checked is the
        least of ``clearance_m`` and half the gap of any positioned item to a zone or the
        fence's edge, so that no leg touches a zone (the planner keeps the full clearance on
        the rest of such a leg, and checks that).

    Raises
    ------
    PlanningError
        Naming the first leg that leaves the free space, or why the zones cannot hold the
        route (a point further than the check's frame converts); ``consequence`` ends it.
    """
    flown = item_legs(
        items, start=start, current=current, home_first=home_first, autopilot=autopilot
    )
    if not flown or not (fence or zones):
        return
    track = np.array([p for leg in flown for p in (leg.a, leg.b)], dtype=np.float64)
    inside, outside, inside_c, outside_c = fence_zones(fence)
    rings = [z for z in zones if not isinstance(z, GeoCircle)]
    circles = [z for z in zones if isinstance(z, GeoCircle)]
    # Home (where the take-off is) is the frame's origin, and, without a fence, bounds the area
    # with the goal and the zones as it did for the planner.
    home = (
        flown[0].a
        if start is None
        else next(((it.lat, it.lon) for it in items if it.has_position), flown[0].a)
    )
    geofence = Mission(
        name="check",
        home=(float(home[0]), float(home[1])),
        goal=(float(track[-1, 0]), float(track[-1, 1])),
        # Without a fence, the area that bounds the check covers every point of the track.
        entries=tuple(
            Entry(MissionItem(Command.NAV_WAYPOINT, Frame.GLOBAL_INT, deg_e7(lat), deg_e7(lon)))
            for lat, lon in track
        ),
        clearance_m=clearance_m,
        fence=tuple(inside),
        no_fly=tuple(outside) + tuple(rings),
        fence_circles=tuple(inside_c),
        no_fly_circles=tuple(outside_c) + tuple(circles),
    )
    frame = LocalFrame(*geofence.frame_origin)
    no_fly = [np.asarray(r, dtype=np.float64).reshape(-1, 2) for r in geofence.no_fly]
    centres = np.array([c.center for c in geofence.no_fly_circles]).reshape(-1, 2)
    points = [track, *(np.asarray(r, dtype=np.float64) for r in (*inside, *no_fly))]
    points += [np.array([c.center for c in inside_c]).reshape(-1, 2), centres]
    far = float(frame.range_m(np.concatenate(points)).max(initial=0.0))
    if not far <= FRAME_RANGE_M:
        raise PlanningError(
            f"safety check failed: the items and zones lie up to {far / 1000:.0f} km apart, "
            f"more than the {FRAME_RANGE_M / 1000:g} km it checks; {consequence}"
        )
    local = frame.to_local(track).reshape(-1, 2, 2)
    if inside or inside_c:  # a fence bounds the area: far zones cannot touch the track
        geofence = _near_track(geofence, frame, local, no_fly, centres)
    try:
        ws = Workspace.from_mission(geofence)
        if near_items:
            ws = _within_items(ws, frame, items, geofence)
    except MissionError as e:
        raise PlanningError(f"safety check failed: {e}; {consequence}") from None
    for i, (leg, ab) in enumerate(zip(flown, local, strict=True)):
        if not ws.path_violations(ab):
            continue
        what = {"rtl": " (the return to launch, flown straight home from the last waypoint: "
                "end with another final action (--final-action land or loiter))",
                "jump": f" (the jump of item {leg.via})"}.get(leg.kind, "")  # fmt: skip
        ends = " → ".join("home" if k is None else f"item {k}" for k in (leg.start, leg.end))
        raise RouteError(
            f"safety check failed: leg {i} of {len(flown)} ({ends}) {ws.describe(ab[0])} → "
            f"{ws.describe(ab[1])} leaves the free space (clearance {ws.clearance_m:g} m){what}; "
            f"{consequence}",
            i,
            len(flown),
        )


def check_mission(
    mission: Mission,
    *,
    upload: bool = True,
    autopilot: int | None = None,
    consequence: str = "nothing was uploaded",
) -> None:
    """:func:`check_items` on a whole mission's items, as they fly, against its own zones.

    The items go in ArduPilot's layout (home first, jump targets as sequence numbers:
    :func:`~uav_planner.items.wire_items`), with the mission's fence and zones and clearance;
    the user's own waypoints may lie within the clearance (``near_items``).

    Parameters
    ----------
    mission
        The mission, with its entries.
    upload
        Whether the items are to be uploaded: an item with no altitude is then an error.
    autopilot
        Whose take-offs the items fly (default: the mission file's firmware type).
    consequence
        The end of the error's line.

    Raises
    ------
    MissionError
        ``upload``, and an item has no altitude.
    PlanningError
        A leg leaves the free space.
    """
    check_items(
        wire_items(mission, Flavour.ARDUPILOT, upload=upload),
        fence_items(mission),
        clearance_m=mission.clearance_m,
        near_items=True,
        autopilot=mission.info.firmware_type if autopilot is None else autopilot,
        consequence=consequence,
    )


NEAR_TRACK_SPARE_M = 1.0
"""Metres beyond the clearance within which a zone is kept for the item check: a zone further
from every leg cannot bring a leg within the clearance, so leaving it out changes no verdict."""


def _near_track(
    geofence: Mission,
    frame: LocalFrame,
    track: NDArray[np.float64],
    no_fly: list[NDArray[np.float64]],
    centres: NDArray[np.float64],
) -> Mission:
    """``geofence`` with only the no-fly zones whose bounding box comes near the track.

    A box is never further from the track than its zone, so a zone left out is further than
    :data:`NEAR_TRACK_SPARE_M` beyond the clearance from every leg (the free space along the
    track is the same with or without it). On a 4 km city of 4 000 zones this is the difference
    between building the check's workspace for every zone and for the few along the route.
    """
    line = shapely.multilinestrings(list(track)) if len(track) else Point(0.0, 0.0)
    reach = geofence.clearance_m + NEAR_TRACK_SPARE_M
    keep_rings: list[Ring] = []
    if no_fly:
        xy = frame.to_local(np.concatenate(no_fly))
        starts = np.cumsum([0] + [len(r) for r in no_fly[:-1]])
        lo, hi = np.minimum.reduceat(xy, starts), np.maximum.reduceat(xy, starts)
        boxes = shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1])
        # A tree query, not every box's distance to the track: 4 000 boxes took 0.14 s.
        near = np.sort(shapely.STRtree(boxes).query(line, predicate="dwithin", distance=reach))
        keep_rings = [geofence.no_fly[i] for i in near]
    keep_circles: list[GeoCircle] = []
    if len(centres):
        radii = np.array([c.radius_m for c in geofence.no_fly_circles])
        gap = shapely.distance(shapely.points(frame.to_local(centres)), line) - radii
        keep_circles = [c for c, g in zip(geofence.no_fly_circles, gap, strict=True) if g <= reach]
    return replace(geofence, no_fly=tuple(keep_rings), no_fly_circles=tuple(keep_circles))


def _within_items(
    ws: Workspace, frame: LocalFrame, items: Sequence[MissionItem], geofence: Mission
) -> Workspace:
    """``ws``, or one at a clearance that half the closest positioned item's gap allows."""
    points = [(it.lat, it.lon) for it in items if it.has_position]
    if not points:
        return ws
    xy = shapely.points(frame.to_local(np.asarray(points, dtype=np.float64)))
    gaps = [shapely.distance(ws.fence.boundary, xy)]
    gaps += [shapely.distance(zone, xy) for zone in ws.zones.values()]
    least = float(np.min(np.concatenate([np.atleast_1d(g) for g in gaps])))
    if least >= ws.clearance_m or least <= 0:  # in a zone: the full check names the leg
        return ws
    return Workspace.from_mission(replace(geofence, clearance_m=0.5 * least))
