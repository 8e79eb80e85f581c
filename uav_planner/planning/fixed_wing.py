"""Routes a fixed wing can fly, written so its firmware flies them, checked on the flown track.

One call per leg, :func:`plan_leg_fixed_wing`: a curvature-bounded Dubins route from a pose to a
point (:mod:`.dubins_rrt`), written as waypoints along its arcs (each turn at a waypoint small,
so the firmware's turn anticipation, :meth:`~uav_planner.vehicle.Airframe.turn_lead_m`, keeps
the aircraft on the arc), then flown through the firmware's guidance (:mod:`uav_planner.flown`)
and checked: the predicted track, not the lines between waypoints, must keep the clearance.
A route whose track would not is planned again with a wider track margin.

:func:`check_flown` checks a whole item list as a plane flies it, in the order its firmware runs
the items (DO_JUMP back edges and repeats) and, for a VTOL, in the mode it flies each leg in: the
predicted track of every leg, every loiter as its circle (:func:`loiter_breaches`), and the
climb-out, forward transitions and landing approaches as the segments they are flown on
(:mod:`.approaches`). Touching the clearance is a breach.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from shapely.geometry import LineString

from ..errors import MissionError, PlanningError
from ..execution import Visit, visits
from ..flown import FlownTrack, NavTarget, fly, initial_heading
from ..geometry.workspace import Workspace
from ..mission import MissionItem
from ..vehicle import Airframe
from ..vocabulary import Command
from .dubins import _KINDS, SAGITTA_M
from .dubins_rrt import DubinsOptions, DubinsRoute, plan_dubins
from .recipes import RECIPES, PlanContext
from .samplers import Sampler
from .shortest import shortest_path

if TYPE_CHECKING:
    from .approaches import Segment
    from .recipes import HeatmapPredictor


MAX_ACCEPTANCE_M = 255
"""Largest acceptance radius ArduPlane stores (one byte of whole metres, ``AP_Mission``)."""


@dataclass(frozen=True)
class FixedWingOptions:
    """How a fixed-wing leg is planned.

    Attributes
    ----------
    search
        The Dubins RRT*'s budget and parameters.
    sampler
        The sampling recipe positions are drawn with (``"informed-rrt-star"``, or a neural one
        with ``model``).
    radius_factor
        Plan at this many minimum turn radii: the guidance needs bank in hand to hold an arc.
    track_margin_m
        Extra clearance the route keeps first, metres, for the flown track's departures from it.
    attempts
        Searches run at most (a margin at which the start, the goal or the exact route is
        blocked is passed over without one): after a breach of the predicted track the margin
        grows to the deviation seen (+2 m); after a search that found nothing with a margin it
        is halved
        (below 4 m: none).
    encoding
        How arcs are written: ``"corners"`` (a waypoint where the tangents meet, its param2 the
        distance at which the turn must begin: the firmware's own anticipation flies the arc) or
        ``"arcs"`` (waypoints on the arc every ``max_turn_deg``).
    max_turn_deg
        Most heading change per written waypoint, degrees (corners: up to 90).
    check_lines
        Also keep the lines between the waypoints in the free space (so a firmware that flew
        to each corner would still be clear).
    wind
        ``(east, north)`` wind the track is predicted in, m/s.
    seed
        Seed of the search's generator.
    guide
        Guide the search by the exact planner's shortest 2D route (:mod:`.shortest`) in the
        free space with the margin: the tree is seeded along it and samples drawn about it
        (:func:`~.dubins_rrt.plan_dubins`); where there is none, the margin is given up
        without a search.
    """

    search: DubinsOptions = field(default_factory=DubinsOptions)
    sampler: str = "informed-rrt-star"
    radius_factor: float = 1.2
    track_margin_m: float = 5.0
    attempts: int = 4
    encoding: str = "corners"
    max_turn_deg: float = 90.0
    check_lines: bool = True
    wind: tuple[float, float] = (0.0, 0.0)
    seed: int = 0
    guide: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius_factor) and self.radius_factor >= 1.0):
            raise ValueError(f"radius factor must be ≥ 1, got {self.radius_factor}")
        if not (math.isfinite(self.track_margin_m) and self.track_margin_m >= 0):
            raise ValueError(f"track margin must be ≥ 0 m, got {self.track_margin_m}")
        if self.attempts < 1:
            raise ValueError("attempts must be ≥ 1")
        if not 1.0 <= self.max_turn_deg <= 90.0:
            raise ValueError(
                f"max turn between waypoints must be in [1, 90]°, got {self.max_turn_deg}"
            )
        if self.encoding not in ("corners", "arcs"):
            raise ValueError(f"encoding must be 'corners' or 'arcs', got {self.encoding!r}")


@dataclass(frozen=True)
class FixedWingLeg:
    """A planned fixed-wing leg.

    Attributes
    ----------
    route
        The Dubins route (poses and pieces).
    path
        ``(k, 2)`` the planned curve, start to goal, metres.
    waypoints
        ``(m, 2)`` where to write WAYPOINT items, start and goal included, metres.
    acceptance
        ``(m,)`` each waypoint's acceptance radius (param2), metres; 0: the firmware's own.
    track
        The track the firmware is predicted to fly through them.
    breaches
        Indices of the track's legs that leave the free space (empty: safe).
    lines_clear
        Whether the lines between the waypoints are in the free space too (or not asked for).
    margin_m
        Track margin the route was planned with, metres.
    attempts
        Searches run.
    """

    route: DubinsRoute
    path: NDArray[np.float64]
    waypoints: NDArray[np.float64]
    acceptance: NDArray[np.float64]
    track: FlownTrack
    breaches: tuple[int, ...]
    lines_clear: bool
    margin_m: float
    attempts: int

    @property
    def ok(self) -> bool:
        """Whether a route was found, its predicted track keeps the clearance and its lines too."""
        return self.route.solved and self.track.finished and not self.breaches and self.lines_clear

    @property
    def interior(self) -> NDArray[np.float64]:
        """``(m − 2, 2)`` the waypoints between start and goal: what to insert into the leg."""
        return self.waypoints[1:-1]


def margin_workspace(ws: Workspace, margin_m: float) -> Workspace:
    """``ws`` with ``margin_m`` more clearance (cached on ``ws``); ``ws`` itself for 0."""
    if margin_m <= 0:
        return ws
    key = f"fixed-wing-margin-{margin_m:.3f}"

    def make() -> Workspace:
        return Workspace(
            ws.frame,
            ws.fence,
            list(ws.zones.values()),
            ws.clearance_m + margin_m,
            geographic=ws.geographic,
        )

    return ws.cached(key, make)


def recipe_sampler(
    name: str,
    ws: Workspace,
    start: ArrayLike,
    goal: ArrayLike,
    model: HeatmapPredictor | None = None,
) -> tuple[Sampler, float]:
    """The sampler a sampling recipe would use for this start and goal, and the engine's step.

    Neural recipes need ``model``. The step is the engine's default for this map
    (:func:`~.planners.default_step`, metres).
    """
    from ..geometry.raster import Raster, obstacle_mask, unet_image
    from .planners import default_step

    recipe = RECIPES.get(name)
    if recipe is None or recipe.make_sampler is None:
        raise PlanningError(f"{name!r} is no sampling planner for fixed-wing routes")
    query = ws.query(start, goal)
    raster = ws.cached("raster", lambda: Raster.for_workspace(ws))
    predict = None
    occ = None
    if recipe.needs_model:
        if model is None:
            raise PlanningError(f"planner {name!r} needs a heatmap model")
        occ = obstacle_mask(ws, raster)
        image = unet_image(ws, query, raster, occ)
        predict = lambda: model.predict(image)  # noqa: E731
    ctx = PlanContext(
        ws=ws,
        query=query,
        raster=raster,
        step_m=default_step(ws, raster),
        predict=predict,
        obstacles=occ,
    )
    return recipe.make_sampler(ctx), ctx.step_m


def arc_waypoints(route: DubinsRoute, max_turn_deg: float) -> NDArray[np.float64]:
    """``(m, 2)`` waypoints of a route: piece ends, and arcs cut every ``max_turn_deg`` or less."""
    if not route.solved:
        return np.zeros((0, 2))
    step = math.radians(max_turn_deg)
    out = [route.poses[0, :2]]
    r = route.radius_m
    for pose, (code, t, p, q) in zip(route.poses[:-1], route.pieces, strict=True):
        x, y, th = pose
        for kind, s in zip(_KINDS[int(code)], (t, p, q), strict=True):
            if s <= 1e-9:
                continue
            m = 1 if kind == 0 else max(1, math.ceil(s / step))
            for _ in range(m):
                ds = s / m
                if kind == 0:
                    x, y = x + ds * r * math.cos(th), y + ds * r * math.sin(th)
                elif kind == 1:
                    x, y = (
                        x + r * (math.sin(th + ds) - math.sin(th)),
                        y - r * (math.cos(th + ds) - math.cos(th)),
                    )
                    th += ds
                else:
                    x, y = (
                        x - r * (math.sin(th - ds) - math.sin(th)),
                        y + r * (math.cos(th - ds) - math.cos(th)),
                    )
                    th -= ds
                out.append(np.array([x, y]))
    pts = np.array(out)
    keep = np.r_[True, np.hypot(*np.diff(pts, axis=0).T) > 0.5]
    keep[-1] = True
    return pts[keep]


def corner_waypoints(
    route: DubinsRoute, max_turn_deg: float = 90.0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Waypoints at the corners of a route's tangent lines, with the acceptance that flies its arcs.

    Each arc is cut into equal parts of at most ``max_turn_deg``; each part becomes one waypoint
    where the tangents at its ends meet, with acceptance radius (param2) ``r·tan(Δ/2)``: the
    distance from that corner to where the arc begins, in the whole metres ArduPlane stores (at
    most :data:`MAX_ACCEPTANCE_M`: longer arcs are cut finer). ArduPlane then starts the turn where the
    planned arc starts (param2 replaces its own turn distance); PX4 at the larger of it and its
    NPFG switch distance.

    Returns
    -------
    tuple
        ``(m, 2)`` waypoints (start and goal included) and ``(m,)`` their acceptance radii, metres
        (0 at the start and goal).
    """
    if not route.solved:
        return np.zeros((0, 2)), np.zeros(0)
    r = route.radius_m
    limit = math.radians(max_turn_deg)
    pts, acc = [route.poses[0, :2].copy()], [0.0]
    for pose, (code, t, p, q) in zip(route.poses[:-1], route.pieces, strict=True):
        x, y, th = pose
        for kind, s in zip(_KINDS[int(code)], (t, p, q), strict=True):
            if s <= 1e-9:
                continue
            if kind == 0:
                x, y = x + s * r * math.cos(th), y + s * r * math.sin(th)
                continue
            m = max(1, math.ceil(s / limit - 1e-9))
            ds = s / m
            half: float = round(r * math.tan(ds / 2.0))  # ArduPlane keeps whole metres
            if half > MAX_ACCEPTANCE_M:
                m = math.ceil(s / (2.0 * math.atan(MAX_ACCEPTANCE_M / r)))
                ds = s / m
                half = round(r * math.tan(ds / 2.0))
            half = r * math.tan(ds / 2.0) if half == 0 else half
            exact = r * math.tan(ds / 2.0)
            for _ in range(m):
                pts.append(np.array([x + exact * math.cos(th), y + exact * math.sin(th)]))
                acc.append(float(half))
                th += kind * ds
                x, y = pts[-1][0] + exact * math.cos(th), pts[-1][1] + exact * math.sin(th)
    pts.append(route.poses[-1, :2].copy())
    acc.append(0.0)
    return np.array(pts), np.array(acc)


def predict_track(
    waypoints: ArrayLike,
    airframe: Airframe,
    heading: float,
    wind: tuple[float, float] = (0.0, 0.0),
    acceptance: ArrayLike | None = None,
) -> FlownTrack:
    """The track the firmware flies from ``waypoints[0]`` at ``heading`` through the rest.

    ``acceptance`` gives each waypoint's param2 (metres; default 0, the firmware's own).
    """
    w = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
    acc = np.zeros(len(w)) if acceptance is None else np.asarray(acceptance, dtype=np.float64)
    targets = [
        NavTarget(i, Command.NAV_WAYPOINT, w[i], acceptance_m=float(acc[i]))
        for i in range(1, len(w))
    ]
    return fly(targets, airframe, (float(w[0, 0]), float(w[0, 1]), heading), wind=wind)


def check_winds(airframe: Airframe) -> list[tuple[float, float]]:
    """The winds a route is checked in, ``(east, north)`` m/s.

    Still air, then the airframe's worst-case wind (:attr:`~uav_planner.vehicle.Airframe.wind_m_s`)
    towards each of the four quarters, as its direction is not known.
    """
    w = airframe.wind_m_s
    return [(0.0, 0.0)] + ([(w, 0.0), (0.0, w), (-w, 0.0), (0.0, -w)] if w > 0 else [])


def _deviation(track: NDArray[np.float64], path: NDArray[np.float64]) -> float:
    line = LineString(path)
    return float(shapely.distance(shapely.points(track), line).max())


def plan_leg_fixed_wing(
    ws: Workspace,
    a: ArrayLike,
    heading_a: float | None,
    b: ArrayLike,
    airframe: Airframe,
    options: FixedWingOptions | None = None,
    *,
    heading_b: float | None = None,
    model: HeatmapPredictor | None = None,
) -> FixedWingLeg:
    """Plan one leg a fixed wing can fly from ``a`` (heading ``heading_a``) to ``b``.

    Parameters
    ----------
    ws
        The workspace (fence, zones, clearance).
    a, b
        ``(2,)`` start and end, metres.
    heading_a, heading_b
        Course at ``a`` and at ``b``, radians anticlockwise from east (``None``: free).
    airframe
        Turn radius and firmware.
    options
        Budget, sampler, margins.
    model
        Heatmap model for a neural sampler.

    Returns
    -------
    FixedWingLeg
        The route, its waypoints and its predicted track; :attr:`FixedWingLeg.ok` says whether
        it is safe (a route whose track breaches after every attempt comes back with its
        breaches, for the caller to report).

    Raises
    ------
    MissionError
        ``a`` or ``b`` is not in the free space.
    """
    o = options or FixedWingOptions()
    start = np.asarray(a, dtype=np.float64).reshape(2)
    goal = np.asarray(b, dtype=np.float64).reshape(2)
    ws.query(start, goal)  # names a start or goal outside the free space
    radius = airframe.turn_radius_m * o.radius_factor
    rng = np.random.default_rng(o.seed)
    margin = o.track_margin_m
    leg: FixedWingLeg | None = None
    searches = 0
    while searches < o.attempts:
        plan_ws = margin_workspace(ws, margin)
        usable, guide = _open_at_margin(plan_ws, start, goal, guide=o.guide)
        route = None
        if usable:
            searches += 1
            sampler, map_step = recipe_sampler(o.sampler, plan_ws, start, goal, model)
            search = o.search
            if search.step_m is None:  # four turn radii, or the engine's step on a large map
                search = replace(search, step_m=max(4.0 * radius, map_step))
            route = plan_dubins(
                plan_ws.grid,
                start,
                goal,
                radius,
                sampler,
                rng,
                start_heading=heading_a,
                goal_heading=heading_b,
                options=search,
                guide=guide,
            )
        if route is None or not route.solved:
            if margin > 0:  # narrow: try half the margin (none below 2 m), trusting the track check
                margin = margin / 2 if margin >= 4.0 else 0.0
                continue
            break
        path = route.polyline()[:, :2]
        if o.encoding == "corners":
            wps, acc = corner_waypoints(route, o.max_turn_deg)
        else:
            wps = arc_waypoints(route, o.max_turn_deg)
            acc = np.zeros(len(wps))
        # Given a wind, in it; else in every wind the whole mission is checked in.
        winds = [o.wind] if o.wind != (0.0, 0.0) else check_winds(airframe)
        tracks = [predict_track(wps, airframe, float(route.poses[0, 2]), w, acc) for w in winds]
        found = [(t, ws.path_violations(t.xy)) for t in tracks]
        # The still-air track, or the first that breaches (its breaches are indices into it).
        track, bad = next(((t, v) for t, v in found if v), found[0])
        lines = not (o.check_lines and ws.path_violations(wps))
        leg = FixedWingLeg(route, path, wps, acc, track, tuple(bad), lines, margin, searches)
        if leg.ok:
            return leg
        dev = max(_deviation(t.xy, path) for t in tracks)
        if not lines:
            dev = max(dev, _deviation(wps, path))
        margin = max(margin, dev) + 2.0
    if leg is not None:
        return leg
    empty = DubinsRoute(
        False, np.zeros((0, 3)), np.zeros((0, 4)), math.inf, radius, 0, 0, 0.0, math.inf
    )
    track = FlownTrack(start[None].copy(), np.zeros(1), (), 0.1, False)
    none = np.zeros((0, 2))
    return FixedWingLeg(empty, none, none, np.zeros(0), track, (), True, margin, searches)


def _open_at_margin(
    plan_ws: Workspace, start: NDArray[np.float64], goal: NDArray[np.float64], *, guide: bool
) -> tuple[bool, NDArray[np.float64] | None]:
    """Whether a search at this margin can succeed, and its guide (the exact route, if asked).

    Not where the start or the goal lies within the margin, nor (with ``guide``) where the
    exact planner finds no 2D route: then there is no Dubins route either.
    """
    try:
        query = plan_ws.query(start, goal)
    except MissionError:
        return False, None
    if not guide:
        return True, None
    length, route = shortest_path(plan_ws, query)
    return math.isfinite(length), route if math.isfinite(length) else None


@dataclass(frozen=True)
class Breach:
    """One place the flown mission leaves the free space.

    Attributes
    ----------
    seq
        Index of the item (in the list checked) whose leg or circle it is.
    what
        ``"track"``, ``"loiter"``, ``"climb-out"``, ``"transition"`` or ``"approach"``.
    message
        One line for the user.
    """

    seq: int
    what: str
    message: str


def _positions(items: list[MissionItem], ws: Workspace) -> dict[int, NDArray[np.float64]]:
    """Local ``(2,)`` position of every positioned item, metres, by index."""
    idx = [i for i, it in enumerate(items) if it.has_position]
    if not idx:
        return {}
    xy = ws.frame.to_local(np.array([[items[i].lat, items[i].lon] for i in idx]))
    return {i: xy[k] for k, i in enumerate(idx)}


def _target(seq: int, it: MissionItem, xy: NDArray[np.float64]) -> NavTarget:
    """How the guidance flies one positioned item."""
    cmd = int(it.command)
    if cmd == 31:  # LOITER_TO_ALT: param2 is the radius
        return NavTarget(seq, cmd, xy, radius_m=float(it.param2))
    if cmd in (17, 18, 19):
        return NavTarget(
            seq,
            cmd,
            xy,
            radius_m=float(it.param3),
            turns=float(it.param1) if cmd == 18 else 1.0,
            time_s=float(it.param1) if cmd == 19 else 0.0,
        )
    acc = float(it.param2) if cmd == Command.NAV_WAYPOINT and math.isfinite(it.param2) else 0.0
    return NavTarget(seq, cmd, xy, acceptance_m=max(acc, 0.0))


def loiter_breaches(
    items: list[MissionItem],
    airframe: Airframe,
    ws: Workspace,
    only: Collection[int] | None = None,
) -> list[Breach]:
    """Every LOITER_* item whose circle, at the radius flown, is not clear of the zones and fence.

    The circle is checked by chords within :data:`~.dubins.SAGITTA_M` of it against the
    planning free space, so touching the clearance is a breach. ``only``: the indices of the
    loiters flown as circles (a VTOL's in forward flight); default all.
    """
    out = []
    for i, xy in _positions(items, ws).items():
        t = _target(i, items[i], xy)
        if not t.loiter or (only is not None and i not in only):
            continue
        r = airframe.loiter_radius(t.radius_m)
        n = max(16, math.ceil(math.pi / math.acos(1.0 - SAGITTA_M / r)))
        ang = np.linspace(0.0, 2.0 * math.pi, n + 1)
        ring = t.xy + r * np.column_stack([np.cos(ang), np.sin(ang)])
        if not ws.segments_free(ring[:-1], ring[1:]).all():
            out.append(
                Breach(
                    t.seq,
                    "loiter",
                    f"item {t.seq}: its loiter circle of {r:.0f} m radius around "
                    f"{ws.describe(t.xy)} is not clear of the zones and the fence "
                    f"(clearance {ws.clearance_m:g} m)",
                )
            )
    return out


def check_flown(
    items: list[MissionItem],
    airframe: Airframe,
    ws: Workspace,
    *,
    home: ArrayLike = (0.0, 0.0),
    heading: float | None = None,
    wind: tuple[float, float] = (0.0, 0.0),
) -> tuple[FlownTrack, list[Breach]]:
    """Fly ``items`` as the plane's firmware would and list where it leaves the free space.

    The items are flown in the order the firmware runs them (:func:`~uav_planner.execution.
    flown_order`: DO_JUMP back edges and repeats, up to the RETURN_TO_LAUNCH's way home), in the
    flight mode it runs them in (:func:`~uav_planner.execution.visits`): forward flight through
    the guidance model, a VTOL's multicopter legs as straight lines. The take-off climb-out,
    every forward transition and every landing approach are checked as the straight segments
    they are flown on (:mod:`.approaches`).

    Parameters
    ----------
    items
        The mission items, in order (a DO_JUMP's param1: the 0-based index of its target).
    airframe
        Speed, bank limit, firmware, kind (a VTOL's legs are flown in their mode).
    ws
        The workspace the items are in.
    home
        ``(2,)`` start position, metres.
    heading
        Course at the start, radians (default: towards the first item more than 1 m away).
    wind
        ``(east, north)`` wind, m/s.

    Returns
    -------
    tuple
        The predicted track (the forward-flight pieces at the model's step, joined by the ends
        of the climb-outs, transitions and multicopter legs), and every breach: loiter circles, climb-outs, transitions and
        approaches that are not clear, and each item whose flown leg leaves the free space.
    """
    from .approaches import blocked, describe, landing_approaches

    h = np.asarray(home, dtype=np.float64).reshape(2)
    pos = _positions(items, ws)
    flown = visits(items, airframe)
    pieces, segments = _fly_visits(items, airframe, flown, pos, h, heading, wind, 1.0)
    # A turn back onto a line straight behind may go either way: the other way is checked too.
    other: list[tuple[FlownTrack, list[int]]] = []
    if any(track.turned_by_bias for track, _ in pieces):
        other, _ = _fly_visits(items, airframe, flown, pos, h, heading, wind, -1.0)
    loitering = {v.seq for v in flown if v.fixed_wing and not v.home}
    breaches = loiter_breaches(items, airframe, ws, only=loitering)
    approaches, _ = landing_approaches(items, airframe, flown, pos)
    segments += [ap.segment for ap in approaches]
    for seg in segments:
        if blocked(ws, seg):
            breaches.append(Breach(seg.seq, seg.kind, describe(seg, ws, airframe, items)))
    seen: set[int] = set()
    for track, seqs in [*pieces, *other]:
        if seqs:
            found = [b for b in _track_breaches(track, seqs, ws) if b.seq not in seen]
            seen.update(b.seq for b in found)
            breaches += found
    return _joined([t for t, _ in pieces], h), breaches


def _fly_visits(
    items: list[MissionItem],
    airframe: Airframe,
    flown: list[Visit],
    pos: dict[int, NDArray[np.float64]],
    h: NDArray[np.float64],
    heading: float | None,
    wind: tuple[float, float],
    turn_bias: float,
) -> tuple[list[tuple[FlownTrack, list[int]]], list[Segment]]:
    """The flown pieces of ``flown`` (each with the items it flies to) and its straight segments.

    ``turn_bias`` picks the way of a turn back onto a line straight behind (+1 left, -1 right;
    :data:`~uav_planner.flown.BEHIND_RAD`).

    Forward-flight runs go through the guidance model from the pose they start at (home, the top
    of a climb-out, the end of a forward transition); multicopter legs are straight lines. The
    climb-outs and transitions are pieces too, with no items: they are checked as segments.
    """
    from .approaches import Segment, ahead, climb_height

    where = {v.seq: (h if v.home else pos[v.seq]) for v in flown}
    segments: list[Segment] = []
    pieces: list[tuple[FlownTrack, list[int]]] = []
    here = h
    course = heading
    run: list[NavTarget] = []
    start: tuple[float, float, float] | None = None

    def flush() -> None:
        nonlocal run, start
        if run and start is not None:
            track = fly(run, airframe, start, wind=wind, turn_bias=turn_bias)
            pieces.append((track, [t.seq for t in run]))
        run, start = [], None

    for k, v in enumerate(flown):
        p = where[v.seq]
        if not v.fixed_wing:
            flush()
            pieces.append((_line(here, p, v.seq), [v.seq]))
            here, course = p, None
            continue
        if start is None:
            rest = [where[w.seq] for w in flown[k:]]
            th = course if course is not None else initial_heading(here, rest)
            start = (float(here[0]), float(here[1]), th)
        if v.takeoff is not None:
            height = climb_height(items[v.takeoff])
            if math.isfinite(height) and height > 0:
                th = initial_heading(here, [where[w.seq] for w in flown[k:]])
                end = here + airframe.climb_out_m(height) * np.array([math.cos(th), math.sin(th)])
                segments.append(Segment("climb-out", v.takeoff, here.copy(), end))
                if v.takeoff != v.seq and not run:
                    # ArduPlane: guided from the launch to the climb's top, then on to the item.
                    start = (float(here[0]), float(here[1]), th)
                    run.append(NavTarget(v.takeoff, Command.NAV_TAKEOFF, end))
        if v.transition:
            end = ahead(here, p, airframe.transition_distance_m)
            segments.append(Segment("transition", v.seq, here.copy(), end))
            flush()
            start = (float(end[0]), float(end[1]), initial_heading(here, [p]))
            pieces.append((_line(here, end, v.seq), []))
        item = items[v.seq]
        target = NavTarget(v.seq, Command.NAV_WAYPOINT, p) if v.home else _target(v.seq, item, p)
        run.append(target)
        here, course = p, None
    flush()
    return pieces, segments


def _line(a: NDArray[np.float64], b: NDArray[np.float64], seq: int) -> FlownTrack:
    """A straight piece ``a → b`` flown to item ``seq``."""
    return FlownTrack(np.vstack([a, b]), np.zeros(2), ((seq, 1),), 0.1, True)


def _track_breaches(track: FlownTrack, seqs: list[int], ws: Workspace) -> list[Breach]:
    """A breach for each item whose part of ``track`` leaves the free space."""
    bad = ws.path_violations(track.xy)
    ends = [n for _, n in track.reached]
    done = [s for s, _ in track.reached]
    out: list[Breach] = []
    seen: set[int] = set()
    for leg in bad:
        k = int(np.searchsorted(ends, leg, side="right"))
        seq = done[k] if k < len(done) else seqs[min(len(done), len(seqs) - 1)]
        if seq in seen:
            continue
        seen.add(seq)
        out.append(
            Breach(
                seq,
                "track",
                f"item {seq}: the flown track leaves the free space at "
                f"{ws.describe(track.xy[leg])} (clearance {ws.clearance_m:g} m)",
            )
        )
    return out


def _joined(tracks: list[FlownTrack], home: NDArray[np.float64]) -> FlownTrack:
    """One track of ``tracks`` in order (sample indices of ``reached`` renumbered)."""
    if not tracks:
        return FlownTrack(home[None].copy(), np.zeros(1), (), 0.1, True)
    if len(tracks) == 1:
        return tracks[0]
    offset = 0
    reached: list[tuple[int, int]] = []
    for t in tracks:
        reached += [(s, n + offset) for s, n in t.reached]
        offset += len(t.xy)
    return FlownTrack(
        np.vstack([t.xy for t in tracks]),
        np.concatenate([t.heading for t in tracks]),
        tuple(reached),
        tracks[0].dt_s,
        all(t.finished for t in tracks),
    )
