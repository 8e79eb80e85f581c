"""Surveys around no-fly zones: mission items, photos and coverage of a planned sweep.

:func:`survey` plans a survey of a WGS84 polygon for a ground station; :func:`regenerate_survey`
replans a ``.plan`` survey (a QGC ``survey`` ComplexItem of a :class:`~uav_planner.mission.Mission`)
in the mission's workspace, so that its transects avoid the zones inside its area. Both give a
:class:`SurveyResult`.

The items follow QGroundControl's ``TransectStyleComplexItem::_buildAndAppendMissionItems``: a
waypoint per point, ``DO_SET_CAM_TRIGG_DIST`` (trigger distance, "one image now") at each
transect's entry and ``DO_SET_CAM_TRIGG_DIST 0`` at its exit; with ``CameraTriggerInTurnAround``
the camera runs from the first point of each cell to its last instead (it stops on the transits
between cells, where QGC's single cell has none); with ``HoverAndCapture`` a held waypoint and an
``IMAGE_START_CAPTURE`` at every photo point.

Coverage is computed apart from the planning: the photos are placed where the autopilot takes
them along the flown path (one at each trigger start and stop, one every trigger distance while
triggering, one per capture); each photo counts for a rectangle of the side spacing across and
the trigger distance along its leg (the part of its footprint that the requested overlaps do not
share), and the coverage is the area of their union within the free survey area over that area.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from ..errors import MissionError
from ..geometry.frames import LocalFrame
from ..geometry.workspace import Workspace, Zone
from ..items import DEFAULT_ACCEPTANCE_RADIUS_M, STOP_HOLD_S
from ..mission import (
    DEFAULT_CLEARANCE_M,
    GeoCircle,
    LatLon,
    MissionItem,
    Ring,
    deg_e7,
)
from ..vocabulary import Command, Frame
from .camera import CameraCalc
from .coverage import CoveragePath, PointKind, Sweep, best_sweep, plan_sweep
from .photos import covered_by, distance_photos, heading, qgc_shots
from .waypoints import corner_stops

HOVER_DELAY_S = 4.0
"""How long the vehicle holds at a hover-and-capture point, seconds (QGC's
``_hoverAndCaptureDelaySeconds``)."""

DEFAULT_SPEED_M_S = 5.0
"""Speed for the flight-time estimate when none is given, m/s (QGC's default hover speed)."""


@dataclass(frozen=True)
class SurveyOptions:
    """QGroundControl's survey options.

    Attributes
    ----------
    angle_deg
        Transect angle, degrees clockwise from north; ``None``: chosen by measurement.
    turnaround_m
        ``TurnAroundDistance``: how far each transect is extended at both ends, metres (less
        where the free space ends sooner).
    fly_alternate
        ``flyAlternateTransects``: every other transect out, the rest on the way back.
    trigger_in_turnaround
        ``CameraTriggerInTurnAround``: the camera keeps triggering through the turns.
    hover_and_capture
        ``HoverAndCapture``: stop and take each photo (multirotors).
    refly_90
        ``Refly90Degrees``: fly the area again with transects at the angle + 90°.
    """

    angle_deg: float | None = None
    turnaround_m: float = 10.0
    fly_alternate: bool = False
    trigger_in_turnaround: bool = True
    hover_and_capture: bool = False
    refly_90: bool = False

    def __post_init__(self) -> None:
        if self.angle_deg is not None and not math.isfinite(self.angle_deg):
            raise MissionError(
                "survey angle", f"must be a finite number of degrees, got {self.angle_deg}"
            )
        if not (math.isfinite(self.turnaround_m) and self.turnaround_m >= 0):
            raise MissionError("survey turnaround", f"must be ≥ 0 m, got {self.turnaround_m}")


@dataclass(frozen=True)
class SurveyResult:
    """A planned survey.

    Attributes
    ----------
    items
        The mission items that fly it (waypoints and camera commands).
    path
        ``(N, 2)`` the points flown, local metres of the workspace's frame.
    photos
        ``(P, 2)`` where the autopilot takes the photos, local metres.
    photo_count
        The photos as QGroundControl counts a survey's ``CameraShots``: per transect the
        ceiling of its length over the trigger distance (per cell, of the path length, when the
        camera triggers in the turns; the captures with hover and capture).
    coverage
        Fraction of the free survey area inside the union of the photos' footprints (oriented to
        the leg flown); of the transects' strips, the footprint's width, when the camera is not
        triggered.
    spacing_coverage
        The same with each photo counted for the side spacing across and the trigger distance
        along only (the part of its footprint the requested overlaps do not share): a strict
        floor, below 1 even for QGC's own pattern, whose outer lines may lie up to a spacing
        inside the area's edge.
    free_area_m2
        Area of the free survey area (the area within the route checker's free space), m².
    length_m
        Length of the path, metres.
    flight_time_s
        ``length_m`` at ``speed_m_s`` plus the waypoints' hold times (hover and capture's, and
        the stops where a cut corner would leave the free space), seconds.
    transect_count, cell_count
        Transects flown and cells of the decomposition (both passes with refly at 90°).
    angle_deg
        The sweep angle, degrees clockwise from north.
    planning_time_s
        Wall time of the planning (not of the coverage check), seconds.
    covered
        The union of the photos' rectangles, metres (for figures).
    free
        The free survey area, metres.
    zones
        The workspace's no-fly zones before clearance, metres (for figures).
    """

    items: tuple[MissionItem, ...]
    path: NDArray[np.float64]
    photos: NDArray[np.float64]
    photo_count: int
    coverage: float
    spacing_coverage: float
    free_area_m2: float
    length_m: float
    flight_time_s: float
    transect_count: int
    cell_count: int
    angle_deg: float
    planning_time_s: float
    covered: BaseGeometry
    free: BaseGeometry
    zones: tuple[BaseGeometry, ...] = ()


@dataclass(frozen=True)
class Altitude:
    """The frame and height of a survey's waypoints.

    Attributes
    ----------
    frame
        MAV_FRAME of the waypoints.
    z
        Their height in that frame, metres.
    """

    frame: int
    z: float


def plan_survey(
    ws: Workspace,
    area: Polygon,
    camera: CameraCalc,
    options: SurveyOptions,
    *,
    start: NDArray[np.float64] | None = None,
    altitude: Altitude | None = None,
    speed_m_s: float = DEFAULT_SPEED_M_S,
) -> SurveyResult:
    """Plan a survey of ``area`` (local metres of ``ws``) in ``ws``'s free space.

    Parameters
    ----------
    ws
        The workspace: fence, zones and clearance; every leg and turnaround stays in its free
        space, and the cells are ordered and joined by its exact shortest routes.
    area
        The survey polygon, metres.
    camera, options
        The camera and QGC's survey options.
    start
        Where the vehicle comes from, metres (``None``: QGC's first corner).
    altitude
        The waypoints' frame and height (default: the camera's distance to the surface, above
        home when it is relative, else above mean sea level).
    speed_m_s
        Ground speed of the flight-time estimate, m/s.

    Raises
    ------
    MissionError
        Nothing of the area is free, or a part of it cannot be reached.
    """
    t0 = time.perf_counter()
    if not area.is_valid or area.area <= 0:
        raise MissionError("survey area", "is not a valid polygon with an area")
    free = shapely.intersection(area, ws.planning_free)
    if free.is_empty or free.area <= 0:
        raise MissionError("survey area", "lies wholly in the no-fly zones or outside the fence")
    sweep = Sweep(
        camera.spacing_m,
        options.turnaround_m,
        options.fly_alternate,
        camera.trigger_distance_m if options.hover_and_capture else 0.0,
    )
    if options.angle_deg is None:
        first = best_sweep(ws, free, area, sweep, start=start)
    else:
        first = plan_sweep(ws, free, area, options.angle_deg, sweep, start=start)
    passes = [first]
    if options.refly_90:
        passes.append(
            plan_sweep(ws, free, area, first.angle_deg + 90.0, sweep, start=first.points[-1])
        )
    return survey_result(
        ws, area, passes, camera, options, altitude=altitude, speed_m_s=speed_m_s, t0=t0
    )


def survey_result(
    ws: Workspace,
    area: BaseGeometry,
    passes: list[CoveragePath],
    camera: CameraCalc,
    options: SurveyOptions,
    *,
    altitude: Altitude | None,
    speed_m_s: float,
    t0: float,
) -> SurveyResult:
    """The items, photos and coverage of planned ``passes`` over ``area`` (local metres of ``ws``).

    Shared by surveys (:func:`plan_survey`) and corridor scans
    (:func:`~.corridor.plan_corridor`); ``t0`` is the ``time.perf_counter()`` the planning
    started at (the coverage check is not timed).
    """
    alt = altitude or Altitude(
        int(Frame.GLOBAL_RELATIVE_ALT_INT if camera.relative else Frame.GLOBAL_INT),
        camera.distance_to_surface_m,
    )
    path = np.concatenate([p.points for p in passes])
    # Where the vehicle, turning early within its acceptance radius, would cut a corner out of
    # the free space (a detour hugging a zone's clearance), it holds at the waypoint instead;
    # hover-and-capture points hold already.
    kinds = np.concatenate([p.kinds for p in passes])
    shots = (PointKind.HOVER, PointKind.ENTRY, PointKind.EXIT)
    hover = camera.trigger_distance_m > 0 and options.hover_and_capture
    held = np.flatnonzero(np.isin(kinds, shots)).tolist() if hover else []
    stops = set(corner_stops(ws, path, DEFAULT_ACCEPTANCE_RADIUS_M, held))
    items, photos = _items(ws.frame, passes, camera, options, alt, stops)
    planning = time.perf_counter() - t0
    checked = shapely.intersection(area, ws.free)
    covered = covered_by(photos, passes, camera.footprint_side_m, camera.footprint_frontal_m)
    strips = covered_by(
        photos, passes, camera.spacing_m, camera.trigger_distance_m or camera.spacing_m
    )
    # The holds: hover and capture's, and the stops at corners the vehicle must not cut.
    hold_s = sum(i.param1 for i in items if i.command == Command.NAV_WAYPOINT)
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    return SurveyResult(
        items=tuple(items),
        path=path,
        photos=np.asarray([p for p, _, _ in photos]).reshape(-1, 2),
        photo_count=qgc_shots(
            passes,
            camera.trigger_distance_m,
            hover=options.hover_and_capture,
            in_turnaround=options.trigger_in_turnaround,
        ),
        coverage=float(shapely.intersection(covered, checked).area / checked.area),
        spacing_coverage=float(shapely.intersection(strips, checked).area / checked.area),
        free_area_m2=float(checked.area),
        length_m=length,
        flight_time_s=length / speed_m_s + hold_s,
        transect_count=sum(len(p.transects) for p in passes),
        cell_count=sum(p.cell_count for p in passes),
        angle_deg=passes[0].angle_deg,
        planning_time_s=planning,
        covered=covered,
        free=checked,
        zones=tuple(ws.no_fly),
    )


def _items(
    frame: LocalFrame,
    passes: list[CoveragePath],
    camera: CameraCalc,
    options: SurveyOptions,
    alt: Altitude,
    stops: set[int],
) -> tuple[list[MissionItem], list[tuple[NDArray[np.float64], float, int]]]:
    """Items of the passes and their photos ``(position, heading, leg)`` (see :func:`distance_photos`).

    The waypoints at ``stops`` (indices into the passes' points) hold :data:`STOP_HOLD_S` (at
    least), so that the vehicle flies to them exactly.
    """
    path = np.concatenate([p.points for p in passes])
    kinds = np.concatenate([p.kinds for p in passes])
    turn, entry, exit_, hover, vertex = (
        int(k)
        for k in (
            PointKind.TURNAROUND,
            PointKind.ENTRY,
            PointKind.EXIT,
            PointKind.HOVER,
            PointKind.VERTEX_PHOTO,
        )
    )
    cells = np.concatenate([p.cells + 10**6 * n for n, p in enumerate(passes)])
    geo = frame.to_geo(path)
    d = camera.trigger_distance_m
    shoot = d > 0
    in_turn = shoot and options.trigger_in_turnaround and not options.hover_and_capture
    hold = HOVER_DELAY_S if options.hover_and_capture else 0.0
    nan = math.nan
    out: list[MissionItem] = []
    photos: list[tuple[NDArray[np.float64], float, int]] = []
    # Stretches (i, j) of the path, from point i to point j, flown with the distance trigger on.
    runs: list[tuple[int, int]] = []
    on_since: int | None = None

    def waypoint(i: int, hold_s: float = 0.0) -> None:
        lat, lon = geo[i]
        out.append(
            MissionItem(
                int(Command.NAV_WAYPOINT),
                alt.frame,
                deg_e7(lat),
                deg_e7(lon),
                alt.z,
                max(hold_s, STOP_HOLD_S) if i in stops else hold_s,
                0.0,
                0.0,
                nan,
            )
        )

    def trigger(i: int, distance: float) -> None:
        nonlocal on_since
        out.append(
            MissionItem(
                int(Command.DO_SET_CAM_TRIGG_DIST),
                int(Frame.MISSION),
                0,
                0,
                0.0,
                distance,
                0.0,
                1.0,
                0.0,
            )
        )
        if on_since is not None:
            runs.append((on_since, i))
        on_since = i if distance > 0 else None

    def capture(i: int) -> None:
        # QGC's item (camera 0, no interval, 1 photo) with 0, not QGC's NaN, in params 4–7:
        # ArduPilot refuses NaN in param4 (``sanity_check_params``: MAV_MISSION_INVALID_PARAM4,
        # QGC issue #12546), and PX4 reads a NaN param7 back as it was sent.
        out.append(
            MissionItem(
                int(Command.IMAGE_START_CAPTURE), int(Frame.MISSION), 0, 0, 0.0, 0.0, 0.0, 1.0, 0.0
            )
        )
        photos.append((path[i], heading(path, i), -1))

    # A cell's first and last points that are not transits (a transit leads to the next cell).
    ends: set[tuple[int, bool]] = set()
    real = kinds != PointKind.TRANSIT
    for c in np.unique(cells):
        idx = np.flatnonzero((cells == c) & real)
        ends |= {(int(idx[0]), True), (int(idx[-1]), False)}
    n = len(path)
    for i, kind in enumerate(kinds.tolist()):
        first, last = (i, True) in ends, (i, False) in ends
        if kind == hover or (
            shoot and options.hover_and_capture and kind in (entry, exit_, vertex)
        ):
            waypoint(i, hold)
            capture(i)
        elif kind == turn and in_turn and (first or last):
            waypoint(i)
            trigger(i, d if first else 0.0)
        elif kind in (entry, vertex) and shoot:
            # QGC starts the trigger at every entry, even while it runs in the turns (so that a
            # resumed mission can refly a transect); a restart at a corridor's bend takes a photo
            # there, whose footprint is turned to the next leg (the photos before and after it
            # are turned to their own legs and leave the bend's outer side open).
            waypoint(i)
            trigger(i, d)
        elif kind == exit_ and shoot and (not in_turn or last):
            waypoint(i)
            trigger(i, 0.0)
        else:
            waypoint(i)
    if on_since is not None:
        runs.append((on_since, n - 1))
    photos += distance_photos(path, runs, d)
    return out, photos


# --- the API -------------------------------------------------------------------------------


def survey(
    area: Sequence[LatLon],
    camera: CameraCalc,
    zones: Sequence[Ring | GeoCircle] = (),
    *,
    options: SurveyOptions | None = None,
    clearance_m: float = DEFAULT_CLEARANCE_M,
    fence: Sequence[Ring] = (),
    start: LatLon | None = None,
    speed_m_s: float = DEFAULT_SPEED_M_S,
) -> SurveyResult:
    """Plan a survey of a polygon around no-fly zones.

    Parameters
    ----------
    area
        The survey polygon, ``(lat, lon)`` degrees (not closed).
    camera
        The camera (:class:`~uav_planner.planning.camera.CameraCalc`): spacing, trigger
        distance and height above the surface.
    zones
        No-fly zones: polygons of ``(lat, lon)`` or :class:`~uav_planner.mission.GeoCircle`.
    options
        QGC's survey options (default :class:`SurveyOptions`: angle chosen by measurement).
    clearance_m
        Distance kept from every zone and from the fence's edge, metres.
    fence
        Inclusion polygons; default: the area grown by the turnaround distance and the
        clearance, so that turnarounds may leave the area as QGC's do.
    start
        Where the vehicle comes from, ``(lat, lon)``; default: the first line's first end.
    speed_m_s
        Ground speed for the flight-time estimate, m/s.

    Returns
    -------
    SurveyResult
        The items, photos, coverage, length and flight time; ``path`` and ``photos`` are in
        metres east and north of the area's first vertex.

    Raises
    ------
    MissionError
        A bad polygon, zone or value, or an area with no free part.
    """
    opts = options or SurveyOptions()
    if len(area) < 3:
        raise MissionError("survey area", f"needs at least 3 vertices, got {len(area)}")
    if not (math.isfinite(speed_m_s) and speed_m_s > 0):
        raise MissionError("speed", f"must be > 0 m/s, got {speed_m_s}")
    frame = LocalFrame(float(area[0][0]), float(area[0][1]))
    poly = Polygon(frame.to_local(np.asarray(area, dtype=np.float64)))
    ws = geo_workspace(frame, poly, zones, clearance_m, fence, opts.turnaround_m)
    here = None if start is None else np.asarray(frame.point_to_local(start))
    return plan_survey(ws, poly, camera, opts, start=here, speed_m_s=speed_m_s)


def geo_workspace(
    frame: LocalFrame,
    area: BaseGeometry,
    zones: Sequence[Ring | GeoCircle],
    clearance_m: float,
    fence: Sequence[Ring],
    turnaround_m: float,
) -> Workspace:
    """The workspace of a survey or corridor given in WGS84, in ``frame``'s metres.

    ``fence`` (inclusion polygons) bounds it, or else ``area`` (metres) grown by the turnaround
    distance and the clearance, so that turnarounds may leave the area as QGC's do.
    """
    local: list[Zone] = []
    for z in zones:
        if isinstance(z, GeoCircle):
            local.append((frame.point_to_local(z.center), z.radius_m))
        else:
            local.append(Polygon(frame.to_local(np.asarray(z, dtype=np.float64))))
    bound = (
        shapely.union_all([Polygon(frame.to_local(np.asarray(r, dtype=np.float64))) for r in fence])
        if fence
        else area.buffer(turnaround_m + clearance_m + 1.0, join_style="mitre")
    )
    return Workspace(frame, bound, local, clearance_m, geographic=True, geo_zones=list(zones))
