"""In-flight replanning: the vehicle's position and changed zones in, the remaining mission out.

A :class:`Replanner` holds one environment (a :class:`~uav_planner.geometry.workspace.Workspace`)
and one goal. Zones come and go with :meth:`Replanner.add_zone` / :meth:`Replanner.remove_zone`
(the workspace is updated incrementally); :meth:`Replanner.replan` plans from where the vehicle
is now to the goal and returns the mission items to upload and the item to make current, or a
:class:`NoRoute` that tells the ground station to loiter (or return) and why.

A vehicle that a new zone's clearance has already swallowed first leaves it by the shortest way
out (ArduPilot users meet vehicles that stop dead there instead: ardupilot/ardupilot#31399).
That exit leg is the only leg allowed inside a clearance, and it is checked on its own terms
(:func:`check_exit`); every other leg goes through the one route checker,
:meth:`~uav_planner.geometry.workspace.Workspace.check_route`, and then the items themselves, in
WGS84, through :func:`~uav_planner.geometry.safety.check_items`.

Nothing here talks MAVLink: ground-station adapters (``uav_planner.mavproxy``) send the items.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import nearest_points

from ..errors import MissionError, OptionsError
from ..geometry.frames import MAX_DISTANCE_M
from ..geometry.safety import check_items
from ..geometry.workspace import PLANNING_MARGIN_M, Query, RouteError, Workspace
from ..geometry.zones import Zone, check_zone
from ..items import DEFAULT_STYLE, RouteStyle, fence_items, route_items
from ..mission import FinalAction, Flavour, GeoCircle, GeoZone, LatLon, Mission, MissionItem
from .planners import Planner
from .result import PlanResult
from .waypoints import corner_stops

FENCE_EDGE = -1
"""The id :class:`ExitLeg` gives the fence's edge when it is what the vehicle is too close to."""

EXIT_TOL_M = 0.005
"""How much deeper into the clearance that held it an exit leg may seem to go, metres (float
rounding of distances measured to the zone's edge)."""

EXIT_EVALS = 100_000
"""Most distances :func:`check_exit` measures to decide one zone's part of an exit leg."""

MAX_PAD = 32
"""Most copies of the first new waypoint put before it so that it sits at the vehicle's current
index (see :meth:`Replanner.replan`)."""

_NUDGES_M = (0.02, 0.05, 0.1, 0.2, 0.5)
"""How far past the edge of the free space an exit leg may end, tried in turn, metres."""


@dataclass(frozen=True)
class ExitLeg:
    """The straight way out of the clearance that held the vehicle when the zones changed.

    Attributes
    ----------
    start, end
        ``(2,)`` local metres: the vehicle's position and the nearest free point.
    zones
        Ids of the zones whose clearance held the vehicle (:data:`FENCE_EDGE` for the fence).
    """

    start: NDArray[np.float64]
    end: NDArray[np.float64]
    zones: tuple[int, ...]

    @property
    def length_m(self) -> float:
        """Length of the leg, metres."""
        return float(np.hypot(*(self.end - self.start)))


@dataclass(frozen=True)
class Replan:
    """A new remaining mission.

    Attributes
    ----------
    items
        The mission items to upload (shaped for the flavour asked for).
    current
        The item to make current after the upload (the first new waypoint when airborne).
    path
        ``(k, 2)`` local metres the vehicle flies: its position (when the new mission takes
        effect, see ``latency_s``), the exit or lookahead point when there is one, the planned
        route to the goal.
    exit
        The exit leg when the vehicle was inside a clearance, else ``None``.
    result
        The planner's result for the part from the exit (or lookahead) point to the goal.
    seconds
        Wall time of :meth:`Replanner.replan`, seconds.
    """

    items: list[MissionItem]
    current: int
    path: NDArray[np.float64]
    exit: ExitLeg | None
    result: PlanResult
    seconds: float

    @property
    def length_m(self) -> float:
        """Length of :attr:`path`, metres."""
        return float(np.hypot(*np.diff(self.path, axis=0).T).sum())


@dataclass(frozen=True)
class NoRoute:
    """No safe route to the goal exists now: the vehicle should do :attr:`action`.

    Attributes
    ----------
    action
        :attr:`FinalAction.LOITER` (hold where it is) or :attr:`FinalAction.RTL`.
    reason
        One line saying why.
    """

    action: FinalAction
    reason: str


class Replanner:
    """Plans the rest of a mission from the vehicle's position whenever the zones change.

    Parameters
    ----------
    target
        The mission (its fence, zones, home, goal, altitude and clearance), or a workspace built
        from one (then ``goal`` and ``home`` are needed unless it has a source mission).
    planner
        A planner, built once (its model loaded once).
    goal, home
        ``(lat, lon)`` degrees; default: the mission's.
    altitude_m
        Flight altitude above home, metres; default: the mission's.
    style
        The final action, acceptance radius and default autopilot of the items, as for
        :func:`~uav_planner.items.route_items`; no speed (the vehicle flies on at its own).
    fallback
        What :class:`NoRoute` asks for: ``LOITER`` or ``RTL``.
    lookahead_s
        Seconds of flight at the vehicle's velocity that the new route starts ahead of its
        reported position, so that the vehicle, which flies on while the route is planned and
        sent, does not turn back to where it was (0: start at the reported position).
    backup
        A planner tried when ``planner`` finds no path, e.g. a recipe without a model for when
        the heatmap did not come within the time budget on a busy machine.

    Raises
    ------
    OptionsError
        A fallback other than LOITER or RTL, a negative lookahead, a NaN altitude, or a style
        with a speed.
    MissionError
        The mission leaves no free space, or its home or goal lies over 1000 km from its origin
        (a home of 0,0 from a vehicle without a position estimate).
    """

    def __init__(
        self,
        target: Mission | Workspace,
        planner: Planner,
        *,
        goal: LatLon | None = None,
        home: LatLon | None = None,
        altitude_m: float | None = None,
        style: RouteStyle = DEFAULT_STYLE,
        fallback: FinalAction = FinalAction.LOITER,
        lookahead_s: float = 1.0,
        backup: Planner | None = None,
    ) -> None:
        if fallback not in (FinalAction.LOITER, FinalAction.RTL):
            raise OptionsError(f"fallback must be loiter or rtl, got {fallback.value}")
        if altitude_m is not None and not math.isfinite(altitude_m):
            raise OptionsError(f"altitude_m must be a finite number of metres, got {altitude_m}")
        if not (math.isfinite(lookahead_s) and lookahead_s >= 0):
            raise OptionsError(f"lookahead_s must be a finite ≥ 0 s, got {lookahead_s}")
        if style.speed_m_s is not None:
            # A DO_CHANGE_SPEED would stand where the first new waypoint is made current.
            raise OptionsError("the replanner keeps the vehicle's speed: give a style without one")
        self.workspace = target if isinstance(target, Workspace) else Workspace.from_mission(target)
        source = target if isinstance(target, Mission) else self.workspace.source
        if source is not None:
            goal = source.goal if goal is None else goal
            home = source.home if home is None else home
        if goal is None or home is None:
            raise OptionsError("a workspace without a source mission needs goal= and home=")
        self.goal: LatLon = goal
        self.home: LatLon = home
        frame = self.workspace.frame
        for name, point in (("home", home), ("goal", goal)):
            far = float(frame.range_m(np.asarray(point, dtype=np.float64)))
            if not far <= MAX_DISTANCE_M:
                raise MissionError(
                    name,
                    f"{name} ({point[0]:.7f}, {point[1]:.7f}) lies {far / 1000:.0f} km from the "
                    f"mission's origin ({frame.lat0:.7f}, {frame.lon0:.7f}), more than the "
                    f"{MAX_DISTANCE_M / 1000:g} km limit",
                    "is the vehicle's home 0,0, from no position estimate yet?",
                )
        ends = (np.asarray(self._local(home)), np.asarray(self._local(goal)))
        base = source if source is not None else self.workspace.to_mission(Query(*ends))
        self.mission = replace(
            base,
            home=self.home,
            goal=self.goal,
            altitude_m=base.altitude_m if altitude_m is None else float(altitude_m),
        )
        self.planner = planner
        self.backup = backup
        self.style = replace(style, acceptance_radius_m=style.acceptance_radius())
        """The items' style, its acceptance radius resolved (metres)."""
        self.fallback = fallback
        self.lookahead_s = float(lookahead_s)
        self._fence = fence_items(self.mission)
        """The mission's fence and zones as FENCE items, for the check of every item list."""
        self._added: dict[int, GeoZone] = {}
        """The zones given to :meth:`add_zone`, in WGS84 as given, by workspace id."""

    # --- zones ------------------------------------------------------------------------------

    def add_zone(self, zone: GeoZone) -> int:
        """Add a no-fly zone given in WGS84 (a ring of ``(lat, lon)`` or a circle); its id.

        Raises
        ------
        MissionError
            Not a valid polygon or circle (:func:`~uav_planner.geometry.zones.check_zone`),
            or it leaves no free space.
        """
        check_zone(zone)
        frame = self.workspace.frame
        local: Zone
        if isinstance(zone, GeoCircle):
            local = (frame.point_to_local(zone.center), float(zone.radius_m))
        else:
            local = Polygon(frame.to_local(np.asarray(zone, dtype=np.float64).reshape(-1, 2)))
        zid = self.workspace.add_zone(local)
        self._added[zid] = zone
        return zid

    def remove_zone(self, zone_id: int) -> None:
        """Remove zone ``zone_id``. Raises :class:`MissionError` if there is none."""
        self.workspace.remove_zone(zone_id)
        self._added.pop(zone_id, None)

    # --- planning ---------------------------------------------------------------------------

    def replan(
        self,
        position: LatLon,
        *,
        velocity: ArrayLike = (0.0, 0.0),
        airborne: bool = True,
        flavour: Flavour | None = None,
        current_seq: int | None = None,
        latency_s: float = 0.0,
    ) -> Replan | NoRoute:
        """The remaining mission from ``position`` to the goal, or why there is none.

        Parameters
        ----------
        position
            The vehicle's ``(lat, lon)``, degrees (home when it is on the ground).
        velocity
            Its ``(east, north)`` ground velocity, m/s (for the lookahead).
        airborne
            Whether it is flying: then the items start with the first new waypoint current
            (the take-off at home stays in the mission but is not flown again).
        flavour
            The vehicle's autopilot, from its heartbeat (ArduPilot: item 0 is home); ``None``:
            the style's.
        current_seq
            The vehicle's current mission item now. An autopilot whose mission changes in
            flight flies on to the item at its current index (ArduCopter's mission change
            detector restarts the current command) until it is told the new current item; so
            when that index lies past the first new waypoint, copies of that waypoint (at most
            :data:`MAX_PAD`) go before it, and it is the item at that index.
        latency_s
            Seconds the vehicle flies on before the new mission takes effect (planning, upload,
            read-back): the route starts where it will then be, ``position + velocity ×
            latency_s``, when it gets there without entering a zone or leaving the fence. That
            matters most for the way out of a clearance, which is planned from there.

        Returns
        -------
        Replan or NoRoute
            ``NoRoute`` when the position cannot be true (not a latitude and longitude, or
            over 1000 km from the mission's origin), the goal is blocked, the vehicle cannot
            leave a clearance by a straight leg that never goes deeper, or the planner finds no
            path.

        Raises
        ------
        PlanningError
            A leg of the new route, or of its items in WGS84
            (:func:`~uav_planner.geometry.safety.check_items`), leaves the free space: a bug,
            and nothing is returned to send.
        MissionError
            The mission's altitude is not finite.
        """
        t0 = time.perf_counter()
        ws = self.workspace
        impossible = self._impossible(position)
        if impossible:
            return NoRoute(self.fallback, impossible)
        p = np.asarray(self._local(position), dtype=np.float64)
        v = np.asarray(velocity, dtype=np.float64).reshape(2)
        if airborne and latency_s > 0 and np.all(np.isfinite(v)):
            p = _on_the_way(ws, p, p + v * latency_s)
        goal = np.asarray(self._local(self.goal), dtype=np.float64)
        exit_leg: ExitLeg | None = None
        start = p
        if airborne and not ws.points_free(p[None])[0]:
            try:
                exit_leg = shortest_exit(ws, p)
            except RouteError as e:
                return NoRoute(self.fallback, str(e))
            start = exit_leg.end
        elif airborne:
            start = self._ahead(p, v)
        try:
            ws.query(start, goal)
        except MissionError as e:
            return NoRoute(self.fallback, str(e))
        tried: list[tuple[Planner, PlanResult]] = []
        for planner in (self.planner, self.backup):
            if planner is not None and not (tried and tried[-1][1].success):
                alt = self.mission.altitude_m
                tried.append((planner, planner.plan(ws, start=start, goal=goal, altitude_m=alt)))
        result = tried[-1][1]
        if not result.success:
            return NoRoute(
                self.fallback,
                "no path to the goal around the zones as they are now: "
                + "; ".join(_no_path(*t) for t in tried),
            )
        route = result.smoothed_path
        path = route if np.array_equal(start, p) else np.vstack([p, route])
        # The last check before the items leave: the exit leg on its own terms, every other leg
        # by the route checker.
        if exit_leg is not None:
            check_exit(ws, exit_leg)
            ws.check_route(route, consequence="nothing was sent")
        else:
            ws.check_route(path, consequence="nothing was sent")
        # On the ground the vehicle takes off where it stands, and an autopilot sets home where
        # it arms: the take-off (and a return home) are there, not at the mission's home.
        here = (float(position[0]), float(position[1]))
        style = self.style if flavour is None else replace(self.style, flavour=flavour)
        radius = style.acceptance_radius()
        items = route_items(
            ws.frame.to_geo(path),
            self.mission if airborne else replace(self.mission, home=here),
            style=style,
            # The corners that turning within the acceptance radius would cut into a zone.
            stops=corner_stops(ws, path, radius),
        )
        first = style.flavour.conventions.first_seq  # the take-off
        current = first + 1 if airborne else first
        if airborne and current_seq is not None and 0 < current_seq - current <= MAX_PAD:
            items[current:current] = [items[current]] * (current_seq - current)
            current = current_seq
        # And the items themselves, in WGS84 as they will fly, from where the vehicle will be
        # (from the exit leg's end, which check_exit passed): one check for every front end.
        check_items(
            items,
            self._fence,
            zones=list(self._added.values()),
            clearance_m=ws.clearance_m,
            start=None if exit_leg is not None or not airborne else _latlon(ws, path[0]),
            current=current if airborne else 0,
            consequence="nothing was sent",
        )
        return Replan(
            items=items,
            current=current,
            path=path,
            exit=exit_leg,
            result=result,
            seconds=time.perf_counter() - t0,
        )

    def _impossible(self, position: LatLon) -> str:
        """Why ``position`` cannot be where this mission's vehicle is, or ``""``.

        Not a latitude and longitude, or further from the mission's origin than the mission
        readers allow anything to be (:data:`~uav_planner.geometry.frames.MAX_DISTANCE_M`): a
        GPS fix at 0,0 before the estimate converged, a corrupted message.
        """
        try:
            lat, lon = (float(v) for v in position)
        except (TypeError, ValueError):
            return f"the vehicle's position {position!r} is not a latitude and longitude"
        if not (abs(lat) <= 90 and abs(lon) <= 180):
            return f"the vehicle's position ({lat:g}, {lon:g}) is not a latitude and longitude"
        far = float(self.workspace.frame.range_m(np.array([lat, lon])))
        if far > MAX_DISTANCE_M:
            return (
                f"the vehicle's position ({lat:.7f}, {lon:.7f}) lies {far / 1000:.0f} km from the "
                f"mission's origin, more than the {MAX_DISTANCE_M / 1000:g} km any of its zones "
                "may: it cannot be true"
            )
        return ""

    def _local(self, point: LatLon) -> tuple[float, float]:
        return self.workspace.frame.point_to_local(point)

    def _ahead(self, p: NDArray[np.float64], velocity: NDArray[np.float64]) -> NDArray[np.float64]:
        """Where the vehicle will be after :attr:`lookahead_s` if the way there is free, else ``p``."""
        if not np.all(np.isfinite(velocity)):
            return p
        s = p + velocity * self.lookahead_s
        ws = self.workspace
        if np.hypot(*(s - p)) < 1e-3 or not ws.segments_free(p[None], s[None])[0]:
            return p
        if not ws.points_free(s[None])[0]:
            return p
        return s


def _latlon(ws: Workspace, p: NDArray[np.float64]) -> LatLon:
    lat, lon = ws.frame.to_geo(p)
    return float(lat), float(lon)


def _no_path(planner: Planner, result: PlanResult) -> str:
    budget = planner.options.time_budget_s
    within = "" if budget is None else f" within its {budget:g} s time budget"
    return f"{result.planner} found none in {result.search.iterations} iterations{within}"


def _on_the_way(
    ws: Workspace, p: NDArray[np.float64], there: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``there`` if the straight way from ``p`` stays in the fence and out of every zone, else ``p``."""
    if np.hypot(*(there - p)) < 1e-3:
        return p
    line = LineString([p, there])
    zones = np.asarray(list(ws.zones.values()), dtype=object)
    if not ws.fence.covers(line) or (
        len(zones) and shapely.relate_pattern(zones, line, "T********").any()
    ):
        return p
    return there


# --- the exit leg -----------------------------------------------------------------------------


def shortest_exit(ws: Workspace, p: ArrayLike) -> ExitLeg:
    """The shortest straight leg from ``p`` (metres, not free) to the planning free space.

    It ends just inside the planning free space (at most 0.5 m past its edge) and is checked by
    :func:`check_exit`.

    Raises
    ------
    RouteError
        No free point near enough, or the straight way out fails :func:`check_exit`.
    """
    xy = np.asarray(p, dtype=np.float64).reshape(2)
    free = ws.planning_free
    if free.is_empty:
        raise RouteError("no free space is left to leave the clearance into", 0, 1)
    edge = np.asarray(nearest_points(free, Point(xy))[0].coords[0], dtype=np.float64)
    away = edge - xy
    norm = float(np.hypot(*away))
    u = away / norm if norm > 0 else np.zeros(2)
    for nudge in _NUDGES_M:
        end = edge + u * nudge
        if ws.points_free(end[None])[0]:
            leg = ExitLeg(xy.copy(), end, _holding(ws, xy))
            check_exit(ws, leg)
            return leg
    raise RouteError(
        f"the vehicle at {ws.describe(xy)} is inside a clearance and no straight way out "
        f"reaches the free space (nearest edge {norm:.1f} m away)",
        0,
        1,
    )


def _holding(ws: Workspace, p: NDArray[np.float64]) -> tuple[int, ...]:
    """Ids of the zones (and :data:`FENCE_EDGE`) whose planning clearance holds point ``p``."""
    reach = ws.clearance_m + PLANNING_MARGIN_M
    pt = Point(p)
    ids = [zid for zid, zone in sorted(ws.zones.items()) if zone.distance(pt) < reach]
    if not ws.fence.covers(pt) or ws.fence.boundary.distance(pt) < reach:
        ids.append(FENCE_EDGE)
    return tuple(ids)


def _signed_distance(shape: BaseGeometry, p: NDArray[np.float64], *, inside_safe: bool) -> float:
    """Distance of point ``p`` to ``shape``'s edge, signed: positive on the side that is safe."""
    pt = Point(p)
    d = float(shape.boundary.distance(pt))
    return d if bool(shape.covers(pt)) == inside_safe else -d


def _within(
    edge: BaseGeometry, a: NDArray[np.float64], b: NDArray[np.float64], reach: float
) -> bool:
    """Whether every point of the segment ``a → b`` lies within ``reach`` metres of ``edge``.

    Exact to :data:`EXIT_TOL_M`: distances are 1-Lipschitz, so on a piece of length ``L`` whose
    ends are ``d0`` and ``d1`` from ``edge`` none is further than ``(d0 + d1 + L) / 2``; pieces
    whose bound is not within ``reach + EXIT_TOL_M`` are halved, at most :data:`EXIT_EVALS`
    distances in all (a leg that needs more is not an honest way out and is refused).
    """
    length = float(np.hypot(*(b - a)))
    lo, hi = np.array([0.0]), np.array([1.0])

    def dist(t: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(
            shapely.distance(edge, shapely.points(a + t[:, None] * (b - a))), dtype=np.float64
        )

    dlo, dhi = dist(lo), dist(hi)
    evals = 2
    limit = reach + EXIT_TOL_M
    while len(lo):
        if np.any(dlo > limit) or np.any(dhi > limit):
            return False
        open_ = (dlo + dhi + (hi - lo) * length) / 2 > limit
        lo, hi, dlo, dhi = lo[open_], hi[open_], dlo[open_], dhi[open_]
        evals += len(lo)
        if evals > EXIT_EVALS:
            return False
        mid = (lo + hi) / 2
        dmid = dist(mid)
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
        dlo, dhi = np.concatenate([dlo, dmid]), np.concatenate([dmid, dhi])
    return True


def _never_deeper(shape: BaseGeometry, line: LineString, *, inside_safe: bool) -> bool:
    """Whether the signed distance to ``shape``'s edge along ``line`` never drops below its start's.

    On the safe side of the edge at the start, the leg must stay on it at least as far from the
    edge (one exact distance); on the wrong side, each piece of the leg still there must be no
    further from the edge than the start is (:func:`_within`); past the edge it is better off.
    """
    a = np.asarray(line.coords[0], dtype=np.float64)
    depth = _signed_distance(shape, a, inside_safe=inside_safe)
    edge = shape.boundary
    if depth >= 0:
        crosses = (
            not shape.covers(line)
            if inside_safe
            else shapely.relate_pattern(shape, line, "T********")
        )
        return not crosses and float(edge.distance(line)) >= depth - EXIT_TOL_M
    wrong = line.difference(shape) if inside_safe else line.intersection(shape)
    pieces = [g for g in getattr(wrong, "geoms", [wrong]) if isinstance(g, LineString)]
    ends = [
        (np.asarray(p.coords[0], dtype=np.float64), np.asarray(p.coords[-1], dtype=np.float64))
        for p in pieces
        if not p.is_empty
    ]
    return all(_within(edge, u, v, -depth) for u, v in ends)


def check_exit(ws: Workspace, leg: ExitLeg) -> None:
    """Raise unless ``leg`` is an honest way out of the clearance that holds its start.

    Honest means: it ends in the free space; it keeps the full clearance from every zone (and
    the fence's edge) that did not hold its start, and enters no zone's interior; and for each
    that did, nowhere along the leg is the signed distance (to the zone, or to the outside of
    the fence) more than :data:`EXIT_TOL_M` below where it started (:func:`_never_deeper`,
    decided exactly, in time and memory bounded whatever the leg's length).

    Raises
    ------
    RouteError
        Naming what the leg does wrong; leg 0 of 1.
    """
    a, b = leg.start, leg.end
    if not ws.points_free(b[None])[0]:
        raise RouteError(f"exit leg ends at {ws.describe(b)}, which is not free", 0, 1)
    line = LineString([a, b])
    c = ws.clearance_m
    for zid, zone in sorted(ws.zones.items()):
        if zid in leg.zones:
            if not _never_deeper(zone, line, inside_safe=False):
                raise RouteError(f"exit leg goes deeper into the clearance of zone {zid}", 0, 1)
        elif zone.distance(line) < c:
            raise RouteError(f"exit leg comes within the clearance of zone {zid}", 0, 1)
    fence = ws.fence
    if FENCE_EDGE in leg.zones:
        if not _never_deeper(fence, line, inside_safe=True):
            raise RouteError("exit leg goes further towards the outside of the fence", 0, 1)
    elif not fence.covers(line) or fence.boundary.distance(line) < c:
        raise RouteError("exit leg comes within the clearance of the fence's edge", 0, 1)
