"""Whole missions: route every leg of the user's item list around the zones, keep the rest.

The data flow (DESIGN.md): the mission's entries give its legs (:func:`uav_planner.track.legs`);
a leg that keeps the clearance from every zone and stays inside the fence is left exactly as it
was; one that does not gets waypoints, planned by the chosen planner in the one workspace of the
mission, inserted before the item it ends at. The items stay the user's: commands, frames,
params and order; jumps are renumbered (:func:`uav_planner.track.insert_entries`).

A user's waypoint within the clearance of a zone (but outside it) is kept where it is, with a
warning: the legs at it leave it by the shortest way into the clear (a straight piece within the
clearance, never touching the zone), and the clearance holds on the rest of them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import LineString, Point
from shapely.ops import nearest_points

from ..autopilots import firmware_conventions
from ..errors import MissionError, PlanningError
from ..geometry.frames import LocalFrame
from ..geometry.workspace import PLANNING_MARGIN_M, Workspace
from ..geometry.zones import default_area
from ..items import DEFAULT_ACCEPTANCE_RADIUS_M, STOP_HOLD_S
from ..mission import Entry, Mission, MissionItem, deg_e7
from ..track import Leg, insert_detours, legs, repeats_forever
from ..vocabulary import GLOBAL_FRAMES, INT_FRAMES, Command, Frame
from .approaches import MissionFlight, Segment, ahead, describe
from .approaches import blocked as blocked_segment
from .mission_edits import check_reach, replan_surveys
from .planners import Planner

if TYPE_CHECKING:
    from ..terrain.zones import ZoneBand
    from ..vehicle import Airframe
    from .over_zones import VerticalZones
from .route_report import LegReport, MissionRoute

TOUCH_GAP_M = 0.01
"""The least distance a route keeps from a zone when the clearance is 0, metres: no output route
touches a zone or the fence (PX4's mission checks count touching as a breach)."""

TRANSITION_END_ACCEPTANCE_M = 1.0
"""param2 of the waypoint a VTOL's forward transition ends at, metres: ArduPlane turns onto the
route there, not its own turn distance before it."""

ESCAPE_STEP_M = 0.05
"""How far past the edge of the clearance an escape from a waypoint within it ends, metres."""


def has_zones(mission: Mission) -> bool:
    """Whether ``mission`` has anything to avoid: a fence or a no-fly zone."""
    return bool(mission.fence or mission.fence_circles or mission.no_fly or mission.no_fly_circles)


def route_mission(
    mission: Mission,
    planner: Planner,
    *,
    workspace: Workspace | None = None,
    airframe: Airframe | None = None,
    vertical: VerticalZones | None = None,
) -> MissionRoute:
    """Route every leg of ``mission`` around its zones (the module's text says how).

    Parameters
    ----------
    mission
        The user's mission, with its entries (a reader's) and zones.
    planner
        Plans the legs that are not free.
    workspace
        ``mission``'s workspace when one is built already; else it is built here.
    airframe
        A fixed wing's (:class:`~uav_planner.vehicle.Airframe`): rerouted legs are then
        curvature-bounded Dubins routes whose waypoints the firmware's own turn anticipation
        flies (:func:`~.fixed_wing.plan_leg_fixed_wing`), and the final check flies the whole
        item list as the firmware would (:func:`~.fixed_wing.check_flown`: tracks, jumps, loiter
        circles, climb-out, transitions, approaches; in the worst-case wind from each quarter
        too). A VTOL's legs are shaped by the mode it flies them in (multicopter legs as a
        multicopter's; a Dubins leg after a forward transition starts where the transition
        ends); its transition items stay where they were. A landing approach is never
        rerouted: one that is not clear is refused; a glide slope steeper than the airframe's
        is a warning. ``None``: legs are shaped for a multicopter.
    vertical
        Zones with a ceiling (or a floor) that a leg may pass over (under) instead of around,
        whichever is shorter in flight time (:mod:`.over_zones`); ``None``: around only.

    Returns
    -------
    MissionRoute
        The routed mission and what became of each leg.

    Raises
    ------
    MissionError
        A positioned item is inside a zone or outside the fence (named by its place in the
        file); exit code 2.
    PlanningError
        A leg cannot be made free (named by its items, and why); exit code 1.
    """
    warnings = list(mission.info.notes)
    original = mission
    if not has_zones(mission) or not any(e.item.has_position for e in mission.entries):
        if airframe is not None and airframe.fixed_wing:
            warnings += MissionFlight.for_mission(mission, airframe, _frame_for(mission)).notes
        kept = tuple(_all_kept(mission))
        return MissionRoute(
            mission, mission, kept, tuple(warnings), mission.clearance_m,
            mission.clearance_source, None, True, planner.name,
        )  # fmt: skip
    check_reach(mission)
    clearance = max(mission.clearance_m, TOUCH_GAP_M)
    if clearance != mission.clearance_m:
        warnings.append(
            f"clearance {mission.clearance_m:g} m: routes keep {TOUCH_GAP_M:g} m from every zone "
            "so that none touches one"
        )
        mission = replace(mission, clearance_m=clearance)
        workspace = None
    ws = workspace or Workspace.from_mission(mission)
    margin = None
    if not (mission.fence or mission.fence_circles):
        _, margin = default_area(
            [tuple(p) for p in ws.frame.to_local(_positions(mission))],
            list(ws.zones.values()),
        )
    mission, regenerated = replan_surveys(mission, ws, warnings)
    router = _Router(mission, ws, planner, airframe)
    near = router.check_points(warnings)
    router.check_approaches(warnings)
    before: dict[int, list[Entry]] = {}
    reports: list[LegReport] = []
    problems: list[str] = []
    detours: list[tuple[int, list[Entry]]] = []
    passed: set[int] = set()
    for leg in legs(mission):
        report, inserted = router.route(leg, near)
        if vertical is not None and report.status != "kept":
            (report, inserted), ids = _over(vertical, router, leg, (report, inserted))
            passed.update(ids)
        reports.append(report)
        if report.status == "impossible":
            problems.append(report.line())
        elif inserted and leg.kind == "jump" and leg.via is not None:
            detours.append((leg.via, inserted))
        elif inserted:
            at = len(mission.entries) if leg.end is None else leg.end
            if leg.kind == "rtl":
                at = leg.via if leg.via is not None else at
            before.setdefault(at, []).extend(inserted)
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise PlanningError(f"{problems[0]}{more}; nothing was written")
    forever = firmware_conventions(mission.info.firmware_type).forever
    entries = insert_detours(mission.entries, before, detours, forever)
    routed = replace(mission, entries=entries)
    bands: tuple[ZoneBand, ...] = ()
    if vertical is not None and passed:
        routed, bands = _leave_out(vertical, router, routed, passed, warnings)
    router.final_check(routed, near)
    return MissionRoute(
        original, routed, tuple(reports), tuple(warnings), clearance,
        mission.clearance_source, margin, False, planner.name, router.planning_time_s, ws,
        regenerated, bands,
    )  # fmt: skip


def _over(
    vertical: VerticalZones, router: _Router, leg: Leg, around: tuple[LegReport, list[Entry]]
) -> tuple[tuple[LegReport, list[Entry]], tuple[int, ...]]:
    """Over, under or around a leg that is not free (:func:`.over_zones.pass_vertically`)."""
    from .over_zones import pass_vertically

    def waypoints(points: NDArray[np.float64], full: NDArray[np.float64]) -> list[Entry]:
        return router._waypoints(leg, points, full, set(), math.nan)

    return pass_vertically(vertical, router.mission, router.ws, leg, around, waypoints)


def _leave_out(
    vertical: VerticalZones, router: _Router, routed: Mission, passed: set[int], warnings: list[str]
) -> tuple[Mission, tuple[ZoneBand, ...]]:
    """``routed`` without the zones passed over or under, checked against them in 3D."""
    from .over_zones import check_passed, leave_out

    routed, bands, warning = leave_out(routed, router.ws, passed, vertical)
    warnings.append(warning)
    router.zone_list = list(router.ws.zones.values())
    router.tree = shapely.STRtree(router.zone_list)
    check_passed(routed, vertical, bands, router.ws.clearance_m)
    return routed, bands


def check_legs(
    mission: Mission, *, workspace: Workspace | None = None, airframe: Airframe | None = None
) -> tuple[list[LegReport], list[str]]:
    """Which of ``mission``'s legs are free, without planning any (what ``validate`` says).

    With a fixed wing's ``airframe``, the mission is also flown as its firmware would fly it, as
    :func:`route_mission`'s final check does (tracks, jumps, loiter circles, climb-out,
    transitions, landing approaches; in the worst-case wind from each quarter too): each place
    the flown track leaves the free space is a warning, and so is each glide slope steeper
    than the airframe's.

    Returns
    -------
    tuple
        One report per leg (status ``"kept"`` when free, ``"crosses"`` when a plan would
        reroute it), and the warnings of :func:`route_mission` (waypoints within the clearance).

    Raises
    ------
    MissionError
        As :func:`route_mission`: a positioned item in a zone or outside the fence.
    """
    warnings = list(mission.info.notes)
    fixed_wing = airframe is not None and airframe.fixed_wing
    if not has_zones(mission):
        if fixed_wing:
            assert airframe is not None
            warnings += MissionFlight.for_mission(mission, airframe, _frame_for(mission)).notes
        return _all_kept(mission), warnings
    mission = replace(mission, clearance_m=max(mission.clearance_m, TOUCH_GAP_M))
    router = _Router(mission, workspace or Workspace.from_mission(mission), None, airframe)
    near = router.check_points(warnings)
    if router.flight is not None:
        warnings += router.flight.notes
        warnings += [
            f"as the firmware flies it, {line}" for line in _flown_breaches(router, mission)
        ]
    out = []
    for leg in legs(mission):
        a, b = (
            np.asarray(router.ws.frame.point_to_local(p), dtype=np.float64) for p in (leg.a, leg.b)
        )
        ends = (
            (-1 if leg.start is None else leg.start, a),
            (-1 if leg.end is None else leg.end, b),
        )
        free = router.leg_free(a, b, [p for k, p in ends if k in near])
        length = float(np.hypot(*(b - a)))
        status, reason = ("kept", "") if free else ("crosses", f"crosses {router._blocker(a, b)}")
        land = router.flight.approach_of.get(ends[1][0]) if router.flight is not None else None
        if not free and land is not None:  # as route() says it: a landing is never rerouted
            status = "impossible"
            reason = (
                f"it is the landing approach of {_label(mission, land)} and {reason}: a landing "
                "approach is flown as it is, never rerouted; move it or the landing"
            )
        out.append(LegReport(leg.kind, *_ends(mission, leg), status, length, length, reason=reason))
    return out, warnings


def _positions(mission: Mission) -> NDArray[np.float64]:
    geo = [mission.home] + [
        (e.item.lat, e.item.lon) for e in mission.entries if e.item.has_position
    ]
    return np.asarray(geo, dtype=np.float64)


def _frame_for(mission: Mission) -> LocalFrame:
    return LocalFrame(*mission.frame_origin)


def _all_kept(mission: Mission) -> list[LegReport]:
    """Every leg of ``mission`` reported as kept (there is nothing to avoid)."""
    frame = _frame_for(mission)
    return [
        LegReport(leg.kind, *_ends(mission, leg), "kept", length, length)
        for leg in legs(mission)
        for length in (_geo_length(frame, leg),)
    ]


def _geo_length(frame: LocalFrame, leg: Leg) -> float:
    a, b = frame.to_local(np.asarray([leg.a, leg.b], dtype=np.float64))
    return float(np.hypot(*(b - a)))


def _label(mission: Mission, index: int | None) -> str:
    if index is None:
        return "home"
    return mission.entries[index].label or f"item {index}"


def _ends(mission: Mission, leg: Leg) -> tuple[str, str]:
    return _label(mission, leg.start), _label(mission, leg.end)


class _Router:
    """The per-mission state of :func:`route_mission`: zones, near points, the planner."""

    def __init__(
        self,
        mission: Mission,
        ws: Workspace,
        planner: Planner | None,
        airframe: Airframe | None = None,
    ) -> None:
        self.mission = mission
        self.airframe = airframe
        self.ws = ws
        self.planner = planner
        self.planning_time_s = 0.0
        self.zone_list = list(ws.zones.values())
        self.tree = shapely.STRtree(self.zone_list)
        self.fence_edge = ws.fence.boundary
        self.flight = (
            MissionFlight.for_mission(mission, airframe, ws.frame)
            if airframe is not None and airframe.fixed_wing
            else None
        )

    def _gap(self, p: NDArray[np.float64]) -> tuple[float, str]:
        """Distance from ``p`` (metres) to the nearest zone or the fence's edge, and which."""
        pt = Point(p)
        best, what = math.inf, ""
        if self.zone_list:
            i = int(self.tree.nearest(pt))
            best, what = (
                float(self.zone_list[i].distance(pt)),
                f"no-fly zone {list(self.ws.zones)[i]}",
            )
            if self.zone_list[i].covers(pt):
                return -1.0, what
        if not self.ws.fence.covers(pt):
            return -1.0, "the fence"
        edge = float(self.fence_edge.distance(pt))
        if edge < best:
            best, what = edge, "the fence"
        return best, what

    def check_points(self, warnings: list[str]) -> dict[int, float]:
        """Refuse positioned items in a zone or outside the fence; warn of those in the clearance.

        Returns ``{entry index (-1: home): its distance to the nearest zone or edge}`` of those.
        """
        near: dict[int, float] = {}
        c = self.ws.clearance_m
        points = [(None, self.mission.home)] + [
            (i, (e.item.lat, e.item.lon))
            for i, e in enumerate(self.mission.entries)
            if e.item.has_position
        ]
        for i, ll in points:
            xy = self.ws.frame.point_to_local(ll)
            gap, what = self._gap(np.asarray(xy))
            name = _label(self.mission, i)
            if gap <= 0:
                where = "outside" if what == "the fence" else "inside"
                raise MissionError(
                    name,
                    f"{name} ({ll[0]:.7f}, {ll[1]:.7f}) is {where} {what}",
                    "move it, or that zone",
                )
            if gap < c + PLANNING_MARGIN_M and i is not None:
                near[i] = gap
                warnings.append(
                    f"{name} ({ll[0]:.7f}, {ll[1]:.7f}) is {gap:.2f} m from {what}, within the "
                    f"{c:g} m clearance: kept where it is, the clearance holds on the rest of its legs"
                )
            elif gap < c + PLANNING_MARGIN_M:
                near[-1] = gap  # home
                warnings.append(
                    f"home is {gap:.2f} m from {what}, within the {c:g} m clearance: the legs "
                    "from it leave by the shortest way"
                )
        return near

    def _radius(self) -> float:
        return self.ws.clearance_m + PLANNING_MARGIN_M + 2 * ESCAPE_STEP_M

    def _key(self, index: int | None) -> int:
        return -1 if index is None else index

    def leg_free(
        self, a: NDArray[np.float64], b: NDArray[np.float64], discs: Sequence[NDArray[np.float64]]
    ) -> bool:
        """Whether the straight leg ``a → b`` keeps the clearance.

        Inside ``discs`` around waypoints within the clearance it must only not touch a zone.
        """
        seg = LineString([a, b]) if not np.array_equal(a, b) else Point(a)
        if not discs:
            return not self.ws.path_violations(np.array([a, b]))
        around = shapely.union_all([Point(d).buffer(self._radius(), 64) for d in discs])
        outer = seg.difference(around)
        for part in getattr(outer, "geoms", [outer]):
            if part.is_empty:
                continue
            coords = np.asarray(part.coords)
            if self.ws.path_violations(coords):
                return False
        return self._untouched(seg.intersection(around))

    def _untouched(self, geom: Any) -> bool:
        """Whether ``geom`` is inside the fence and at a positive distance from every zone."""
        if geom.is_empty:
            return True
        if not self.ws.fence.contains(geom):
            return False
        hits = self.tree.query(geom, predicate="dwithin", distance=TOUCH_GAP_M)
        return len(hits) == 0

    def _escape(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """The nearest point to ``p`` in the planning free space, a little inside it."""
        q = np.asarray(nearest_points(self.ws.planning_free, Point(p))[0].coords[0])
        d = q - p
        n = float(np.hypot(*d))
        for step in (ESCAPE_STEP_M, 4 * ESCAPE_STEP_M, 16 * ESCAPE_STEP_M):
            cand = q + (d / n) * step if n > 0 else q
            if self.ws.points_free(cand[None])[0]:
                return cand
        return q

    def route(self, leg: Leg, near: dict[int, float]) -> tuple[LegReport, list[Entry]]:
        """The report of one leg and the entries to insert before its end."""
        mission = self.mission
        start, end = _ends(mission, leg)
        frame = self.ws.frame
        a, b = (np.asarray(frame.point_to_local(p), dtype=np.float64) for p in (leg.a, leg.b))
        length = float(np.hypot(*(b - a)))
        k_start = self._key(leg.start)
        k_end = -1 if leg.end is None else leg.end
        discs = [p for k, p in ((k_start, a), (k_end, b)) if k in near]
        if self.leg_free(a, b, discs):
            return LegReport(leg.kind, start, end, "kept", length, length), []
        blocked = self._blocker(a, b)
        last = leg.via is None or leg.via + 1 >= len(mission.entries)
        if leg.kind == "jump" and last and not repeats_forever(mission.entries[leg.via or 0].item):
            return LegReport(
                leg.kind, start, end, "impossible", length, math.nan,
                reason=f"the jump of {_label(mission, leg.via)} crosses {blocked}, and as the last "
                "item it leaves no room for a detour the last pass would skip; add an item "
                "after it",
            ), []  # fmt: skip
        land = self.flight.approach_of.get(k_end) if self.flight is not None else None
        if land is not None:
            return LegReport(
                leg.kind, start, end, "impossible", length, math.nan,
                reason=f"it is the landing approach of {_label(mission, land)} and crosses "
                f"{blocked}: a landing approach is flown as it is, never rerouted; move it or "
                "the landing",
            ), []  # fmt: skip
        pa = self._escape(a) if k_start in near else a
        pb = self._escape(b) if k_end in near else b
        if self._flies_fixed_wing(leg):
            return self._fixed_wing(leg, a, b, pa, pb, length, blocked)
        assert self.planner is not None, "a route needs a planner"
        try:
            result = self.planner.plan(self.ws, start=pa, goal=pb)
        except MissionError as e:
            return LegReport(
                leg.kind, start, end, "impossible", length, math.nan, reason=str(e)
            ), []
        self.planning_time_s += result.total_time_s or result.planning_time_s
        if not result.success:
            why = (
                f"no way around {blocked} in the free space (clearance {self.ws.clearance_m:g} m)"
                if self.planner.recipe.solve is not None or result.floor is not None
                else f"{result.planner} found no path around {blocked} in {result.search.iterations} iterations"
            )
            return LegReport(leg.kind, start, end, "impossible", length, math.nan, reason=why), []
        path = np.asarray(result.smoothed_path, dtype=np.float64)
        inner = path[1:-1]
        points = [p for p in (pa,) if not np.array_equal(pa, a)] + list(inner)
        points += [p for p in (pb,) if not np.array_equal(pb, b)]
        stops = {k - 1 + (0 if np.array_equal(pa, a) else 1) for k in result.stops}
        full = np.vstack([a, *points, b]) if points else np.vstack([a, b])
        new_length = float(np.hypot(*np.diff(full, axis=0).T).sum())
        entries = self._waypoints(
            leg, np.asarray(points).reshape(-1, 2), full, stops, result.acceptance_radius_m
        )
        report = LegReport(
            leg.kind, start, end, "rerouted", length, new_length, len(entries),
            reason=f"the straight leg crosses {blocked}",
        )  # fmt: skip
        return report, entries

    def _fixed_wing(
        self,
        leg: Leg,
        a: NDArray[np.float64],
        b: NDArray[np.float64],
        pa: NDArray[np.float64],
        pb: NDArray[np.float64],
        length: float,
        blocked: str,
    ) -> tuple[LegReport, list[Entry]]:
        """A fixed wing's reroute: a Dubins route from the course it arrives on."""
        from .fixed_wing import plan_leg_fixed_wing

        assert self.airframe is not None and self.flight is not None
        start, end = _ends(self.mission, leg)
        heading = self._course_into(leg)
        lead: list[NDArray[np.float64]] = []
        if leg.kind == "leg" and leg.end in self.flight.transition_to:
            # A VTOL flies its forward transition straight towards the next position: the
            # Dubins route starts where it ends, on its course.
            seg = Segment(
                "transition", leg.end, pa, ahead(pa, pb, self.airframe.transition_distance_m)
            )
            if blocked_segment(self.ws, seg):
                why = describe(seg, self.ws, self.airframe, list(self.mission.items))
                return LegReport(
                    leg.kind, start, end, "impossible", length, math.nan, reason=why
                ), []
            heading = float(math.atan2(*(pb - pa)[::-1]))
            pa = seg.b
            lead = [seg.b]
        try:
            flown = plan_leg_fixed_wing(self.ws, pa, heading, pb, self.airframe)
        except MissionError as e:
            return LegReport(
                leg.kind, start, end, "impossible", length, math.nan, reason=str(e)
            ), []
        if not flown.ok:
            why = (
                f"no route a fixed wing of {self.airframe.turn_radius_m:.0f} m turn radius can "
                f"fly around {blocked} keeps the {self.ws.clearance_m:g} m clearance on its track"
            )
            return LegReport(leg.kind, start, end, "impossible", length, math.nan, reason=why), []
        points = np.asarray([*lead, *flown.interior], dtype=np.float64).reshape(-1, 2)
        full = np.vstack([a, *points, b]) if len(points) else np.vstack([a, b])
        entries = self._waypoints(leg, points, full, set(), 0.0)
        radii = [*([TRANSITION_END_ACCEPTANCE_M] * len(lead)), *flown.acceptance[1:-1]]
        entries = [
            replace(e, item=replace(e.item, param2=float(r)))
            for e, r in zip(entries, radii, strict=True)
        ]
        report = LegReport(
            leg.kind, start, end, "rerouted", length, float(flown.route.length_m), len(entries),
            reason=f"the straight leg crosses {blocked}; a {self.airframe.turn_radius_m:.0f} m "
            "turn radius route",
        )  # fmt: skip
        return report, entries

    def _flies_fixed_wing(self, leg: Leg) -> bool:
        """Whether ``leg`` is flown in forward flight (a VTOL's mode at its end, or its jump's)."""
        if self.flight is None:
            return False
        key = leg.via if leg.kind != "leg" else leg.end
        modes = self.flight.fixed_wing_to
        return modes[key] if key is not None and key < len(modes) else True

    def check_approaches(self, warnings: list[str]) -> None:
        """Add the landings that cannot be flown as planned to ``warnings``.

        Raises :class:`~uav_planner.errors.PlanningError` on a landing approach that is not
        clear: a landing is never rerouted.
        """
        if self.flight is None or self.airframe is None:
            return
        warnings.extend(self.flight.notes)
        bad = [
            describe(ap.segment, self.ws, self.airframe, list(self.mission.items))
            for ap in self.flight.approaches
            if blocked_segment(self.ws, ap.segment)
        ]
        if bad:
            more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
            raise PlanningError(f"{bad[0]}{more}; nothing was written")

    def _course_into(self, leg: Leg) -> float | None:
        """The course the vehicle flies as it reaches the leg's start, radians from east."""
        before = [
            (e.item.lat, e.item.lon)
            for e in self.mission.entries[: (leg.start or 0) + (0 if leg.start is None else 1)]
            if e.item.has_position
        ]
        track = [self.mission.home, *before] if leg.start is not None else []
        if len(track) < 2:
            return None
        p, q = (np.asarray(self.ws.frame.point_to_local(t), dtype=np.float64) for t in track[-2:])
        d = q - p
        return float(math.atan2(d[1], d[0])) if np.hypot(*d) > 1.0 else None

    def _check_flown(self, routed: Mission) -> None:
        """Raise if the firmware would fly ``routed`` (tracks, loiter circles) out of the clear."""
        breaches = _flown_breaches(self, routed)
        if breaches:
            more = f" (and {len(breaches) - 1} more)" if len(breaches) > 1 else ""
            raise PlanningError(
                f"safety check failed: as the firmware flies it, {breaches[0]}{more}; "
                "nothing was written"
            )

    def _blocker(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> str:
        seg = LineString([a, b])
        hits = self.tree.query(seg, predicate="dwithin", distance=self.ws.clearance_m)
        ids = list(self.ws.zones)
        if len(hits):
            names = sorted(ids[int(h)] for h in hits)
            shown = ", ".join(str(n) for n in names[:3]) + (" …" if len(names) > 3 else "")
            return f"no-fly zone{'s' if len(names) > 1 else ''} {shown} (or their clearance)"
        return "the fence's edge (or its clearance)"

    def _waypoints(
        self,
        leg: Leg,
        points: NDArray[np.float64],
        full: NDArray[np.float64],
        stops: set[int],
        acceptance_m: float,
    ) -> list[Entry]:
        """Waypoint entries at ``points`` (metres): the leg's frame, altitude and radius."""
        entries = self.mission.entries
        target = entries[leg.end].item if leg.end is not None else None
        source = entries[leg.start].item if leg.start is not None else None
        ref = target if target is not None and target.frame in GLOBAL_FRAMES else source
        frame = (
            INT_FRAMES.get(ref.frame, ref.frame)
            if ref is not None
            else Frame.GLOBAL_RELATIVE_ALT_INT
        )
        za = _altitude_at(self.mission, leg.start, leg.end, frame)
        zb = (
            target.z
            if target is not None and INT_FRAMES.get(target.frame, target.frame) == frame
            else za
        )
        if not math.isfinite(zb):
            zb = za
        if not math.isfinite(za):
            za = zb
        radius = acceptance_m
        if (
            target is not None
            and target.command == Command.NAV_WAYPOINT
            and math.isfinite(target.param2)
            and target.param2 > 0
        ):
            radius = target.param2
        if not math.isfinite(radius):
            radius = DEFAULT_ACCEPTANCE_RADIUS_M
        seg = np.hypot(*np.diff(full, axis=0).T)
        total = float(seg.sum()) or 1.0
        along = np.cumsum(seg)[:-1] / total
        tgt_entry = entries[leg.end] if leg.end is not None else None
        src_entry = entries[leg.start] if leg.start is not None else None
        group = (
            tgt_entry.group
            if tgt_entry is not None
            and src_entry is not None
            and tgt_entry.group == src_entry.group
            else None
        )
        mode = tgt_entry.altitude_mode if tgt_entry is not None else None
        alt_a = _mode_altitude(self.mission, leg.start)
        alt_b = tgt_entry.altitude if tgt_entry is not None else None
        geo = self.ws.frame.to_geo(points) if len(points) else np.zeros((0, 2))
        out: list[Entry] = []
        for k, ((lat, lon), f) in enumerate(zip(geo, along, strict=True)):
            z = za + (zb - za) * float(f) if math.isfinite(za) else math.nan
            altitude = None
            if mode is not None and alt_b is not None:
                altitude = alt_b if alt_a is None else alt_a + (alt_b - alt_a) * float(f)
            item = MissionItem(
                Command.NAV_WAYPOINT, frame, deg_e7(float(lat)), deg_e7(float(lon)),
                round(z, 3) if math.isfinite(z) else math.nan,
                param1=STOP_HOLD_S if k in stops else 0.0, param2=radius, param3=0.0,
                param4=math.nan,
            )  # fmt: skip
            out.append(Entry(item, altitude_mode=mode, altitude=altitude, group=group))
        return out

    def final_check(self, routed: Mission, near: dict[int, float]) -> None:
        """The last check of every leg of ``routed`` before it leaves: raise on any violation."""
        from ..geometry.safety import check_mission

        shifted = _near_positions(routed, self.mission, near)
        # The independent checker: its own frame and workspace, every leg and the RTL home; no
        # leg may touch a zone, and the clearance holds but near the user's own waypoints.
        check_mission(routed, upload=False, consequence="nothing was written")
        if self.airframe is not None and self.airframe.fixed_wing:
            self._check_flown(routed)
        for leg in legs(routed):
            a, b = (
                np.asarray(self.ws.frame.point_to_local(p), dtype=np.float64)
                for p in (leg.a, leg.b)
            )
            discs = [p for p in (a, b) if any(np.allclose(p, s, atol=0.02) for s in shifted)]
            if not self.leg_free(a, b, discs):
                raise PlanningError(
                    f"safety check failed: the leg {_label(routed, leg.start)} → "
                    f"{_label(routed, leg.end)} comes within the {self.ws.clearance_m:g} m "
                    "clearance of a zone; nothing was written"
                )


def _flown_breaches(router: _Router, routed: Mission) -> list[str]:
    """Where the firmware's flown track of ``routed`` leaves the free space, one line each.

    In still air, and with the airframe's worst-case wind from each of the four quarters
    (the wind's direction is not known).
    """
    from .fixed_wing import check_flown, check_winds

    af = router.airframe
    assert af is not None
    home = np.asarray(router.ws.frame.point_to_local(routed.home), dtype=np.float64)
    w = af.wind_m_s
    out: list[str] = []
    for wind in check_winds(af):
        _, breaches = check_flown(list(routed.items), af, router.ws, home=home, wind=wind)
        blown = f" (in a {w:g} m/s wind towards {math.degrees(math.atan2(wind[0], wind[1])) % 360:.0f}°)"
        out += [b.message + (blown if wind != (0.0, 0.0) else "") for b in breaches]
        if out:
            break
    return out


def _near_positions(
    routed: Mission, original: Mission, near: dict[int, float]
) -> list[NDArray[np.float64]]:
    """Local positions of the waypoints (and home) that lie within the clearance."""
    frame = _frame_for(original)
    out = []
    for k in near:
        ll = (
            original.home
            if k == -1
            else (original.entries[k].item.lat, original.entries[k].item.lon)
        )
        out.append(np.asarray(frame.point_to_local(ll), dtype=np.float64))
    return out


def _altitude_at(mission: Mission, start: int | None, end: int | None, frame: int) -> float:
    """The altitude in ``frame`` the vehicle holds as it leaves ``start`` for ``end``.

    The last altitude in that frame set up to ``start`` (from home: by the items before ``end``,
    such as a take-off without a position); NaN if none is.
    """
    upto = start + 1 if start is not None else (len(mission.entries) if end is None else end)
    for e in reversed(mission.entries[:upto]):
        it = e.item
        same = INT_FRAMES.get(it.frame, it.frame) == frame and math.isfinite(it.z)
        if same and (it.has_position or it.command == Command.NAV_TAKEOFF):
            return float(it.z)
    return math.nan


def _mode_altitude(mission: Mission, index: int | None) -> float | None:
    if index is None:
        return None
    return mission.entries[index].altitude
