"""Corridor scans around no-fly zones: QGroundControl's ``CorridorScan`` pattern, cut at the zones.

:func:`corridor` plans one along a WGS84 polyline for a ground station; :func:`plan_corridor`
in a workspace (``plan`` replans a ``.plan``'s CorridorScan with it,
:func:`~.regenerate.regenerate_survey`).

QGC (``CorridorScanComplexItem::_rebuildTransectsPhase1``) flies ``ceil(width / spacing)``
transects along the corridor's polyline, each the polyline offset sideways
(:func:`offset_polyline`) by ``width/2 − spacing/2 − i·spacing`` (a single transect is the
polyline itself), with its interior vertices as plain waypoints, turnarounds extending its first and last
edges, and every other transect flown back; ``EntryPoint`` reverses the order of the transects
(bit 0) and the direction of the first (bit 1). The corridor's area is the polyline offset by
±width/2, joined.

Around zones each transect is clipped to the workspace's planning free space: its pieces are
grouped into cells by the survey's boustrophedon decomposition (:func:`~.sweep.decompose`, with
positions along the centre polyline), and the cells are ordered, flown and joined by the exact
shortest routes as a survey's are (:func:`~.coverage.route_cells`); turnarounds stop short of the
zones. The items, photos and coverage are a survey's (:func:`~.survey.survey_result`). Without
zones the pattern is QGC's own; planned anew around zones it also takes a photo at each bend
(:attr:`CorridorOptions.photo_at_bends`).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import LineString, Polygon
from shapely.geometry.base import BaseGeometry

from ..errors import MissionError
from ..geometry.frames import LocalFrame
from ..geometry.workspace import Workspace
from ..mission import DEFAULT_CLEARANCE_M, GeoCircle, LatLon, Ring
from .camera import CameraCalc
from .coverage import PointKind, Sweep, cell_transects, route_cells
from .survey import (
    DEFAULT_SPEED_M_S,
    Altitude,
    SurveyOptions,
    SurveyResult,
    geo_workspace,
    survey_result,
)
from .sweep import INSET_M, MIN_TRANSECT_M, decompose, qgc_scale, scaled

MIN_SPACING_M = 0.5
"""Below this spacing QGC flies a single transect on the polyline (``_calcTransectSpacing``)."""

_SAME_S_M = 1e-9
"""Positions along the centre polyline this close, metres, are one (rounding of the clipping)."""


@dataclass(frozen=True)
class CorridorOptions:
    """QGroundControl's corridor scan options.

    Attributes
    ----------
    width_m
        ``CorridorWidth``: the corridor's full width across the polyline, metres.
    entry_point
        ``EntryPoint`` 0–3: bit 0 starts on the other side, bit 1 at the other end (without
        zones; around them the vehicle enters where the route from where it comes is shortest).
    turnaround_m
        ``TurnAroundDistance``: how far each transect's ends are extended, metres (less where
        the free space ends sooner).
    trigger_in_turnaround
        ``CameraTriggerInTurnAround``: the camera keeps triggering through the turns.
    hover_and_capture
        ``HoverAndCapture``: stop and take a photo every trigger distance along the transects.
    photo_at_bends
        Take a photo at every bend of a transect too (not QGC's: its items fly a bend as a
        plain waypoint, and the photos on either side, turned to their own legs, leave the
        bend's outer side uncovered when the footprint is no wider than the spacing).
    """

    width_m: float
    entry_point: int = 0
    turnaround_m: float = 10.0
    trigger_in_turnaround: bool = True
    hover_and_capture: bool = False
    photo_at_bends: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.width_m) and self.width_m >= 0):
            raise MissionError("corridor width", f"must be ≥ 0 m, got {self.width_m}")
        if self.entry_point not in range(4):
            raise MissionError("corridor entry point", f"must be 0 to 3, got {self.entry_point}")
        # The survey's options check the turnaround.
        self.as_survey()

    def as_survey(self) -> SurveyOptions:
        """The survey options the items are built with (same camera conventions)."""
        return SurveyOptions(
            angle_deg=0.0,
            turnaround_m=self.turnaround_m,
            trigger_in_turnaround=self.trigger_in_turnaround,
            hover_and_capture=self.hover_and_capture,
        )


def offset_polyline(xy: NDArray[np.float64], distance_m: float) -> NDArray[np.float64]:
    """``(n, 2)`` the polyline ``xy`` offset ``distance_m`` to the left of its direction, metres.

    As ``QGCMapPolyline::offsetPolyline``: each edge is moved sideways, the new interior vertices
    are where consecutive moved edges' lines cross (the next edge's far end where they are
    parallel, as QGC), the ends are the first and last moved edges' ends.
    """
    a, b = xy[:-1], xy[1:]
    d = b - a
    length = np.hypot(*d.T)
    left = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.maximum(length, 1e-12)[:, None]
    p1, p2 = a + distance_m * left, b + distance_m * left
    out = [p1[0]]
    for i in range(1, len(d)):
        u, v = p2[i - 1] - p1[i - 1], p2[i] - p1[i]
        den = u[0] * v[1] - u[1] * v[0]
        if den == 0:
            out.append(p2[i])
        else:
            w = p1[i] - p1[i - 1]
            out.append(p1[i - 1] + u * (w[0] * v[1] - w[1] * v[0]) / den)
    out.append(p2[-1])
    return np.asarray(out)


def corridor_offsets(width_m: float, spacing_m: float) -> NDArray[np.float64]:
    """The transects' offsets to the left of the polyline, metres, in QGC's order."""
    spacing = spacing_m if spacing_m >= MIN_SPACING_M else 100000.0
    count = math.ceil(width_m / spacing) if width_m > 0 else 1
    if count == 1:
        return np.zeros(1)
    return width_m / 2 - spacing / 2 - spacing * np.arange(count, dtype=np.float64)


def corridor_polygon(xy: NDArray[np.float64], width_m: float) -> BaseGeometry:
    """The corridor's area: the polyline offset by ±``width_m``/2, joined (made valid), metres."""
    ring = np.concatenate(
        [offset_polyline(xy, width_m / 2), offset_polyline(xy, -width_m / 2)[::-1]]
    )
    poly = Polygon(ring)
    return poly if poly.is_valid else shapely.make_valid(poly).buffer(0)


def corridor_area(xy: NDArray[np.float64], width_m: float, lat0_deg: float) -> BaseGeometry:
    """The corridor's area around ``xy`` (local ENU metres at latitude ``lat0_deg``), as QGC's.

    Drawn in QGC's tangent plane (:func:`~.sweep.qgc_scale`) and brought back to ENU metres.
    """
    scale = qgc_scale(lat0_deg)
    return scaled(corridor_polygon(np.asarray(xy, dtype=np.float64) * scale, width_m), 1 / scale)


@dataclass(frozen=True)
class _Line:
    """One transect's polyline and its positions ``s`` along the centre polyline."""

    xy: NDArray[np.float64]
    s: NDArray[np.float64]  # (n,) the centre's arc length at each vertex

    def at(self, s: float) -> NDArray[np.float64]:
        j = int(np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2))
        span = self.s[j + 1] - self.s[j]
        f = 0.0 if span <= 0 else (s - self.s[j]) / span
        return self.xy[j] + f * (self.xy[j + 1] - self.xy[j])

    def points(self, s0: float, s1: float) -> NDArray[np.float64]:
        """The polyline from ``s0`` to ``s1``; a cut end moved :data:`INSET_M` inwards."""
        inner = [self.xy[j] for j in range(len(self.s)) if s0 < self.s[j] < s1]
        pts = np.asarray([self.at(s0), *inner, self.at(s1)])
        cuts = (s0 > self.s[0] + _SAME_S_M, s1 < self.s[-1] - _SAME_S_M)
        for end, nxt, cut in ((0, 1, cuts[0]), (-1, -2, cuts[1])):
            if cut:
                step = pts[nxt] - pts[end]
                pts[end] = pts[end] + step * min(INSET_M / max(np.hypot(*step), 1e-12), 0.5)
        return pts


def _clip(
    lines: list[_Line], free: BaseGeometry
) -> tuple[list[list[tuple[float, float]]], dict[tuple[int, float], NDArray[np.float64]]]:
    """Each line's pieces in ``free`` as ``(s0, s1)``, and each piece's points by ``(k, s0)``."""
    segs = [(k, j) for k, ln in enumerate(lines) for j in range(len(ln.xy) - 1)]
    cut = shapely.intersection(shapely.linestrings([lines[k].xy[j : j + 2] for k, j in segs]), free)
    spans: list[list[tuple[float, float]]] = [[] for _ in lines]
    for (k, j), geom in zip(segs, cut, strict=True):
        a, b = lines[k].xy[j], lines[k].xy[j + 1]
        ab = b - a
        n2 = float(ab @ ab)
        s_a, s_b = lines[k].s[j], lines[k].s[j + 1]
        for part in shapely.get_parts(geom):
            if not isinstance(part, LineString) or part.length <= 0:
                continue
            xy = shapely.get_coordinates(part)
            f = np.sort(np.clip((xy[[0, -1]] - a) @ ab / max(n2, 1e-12), 0.0, 1.0))
            spans[k].append((float(s_a + f[0] * (s_b - s_a)), float(s_a + f[1] * (s_b - s_a))))
    pieces: list[list[tuple[float, float]]] = []
    points: dict[tuple[int, float], NDArray[np.float64]] = {}
    for k, line in enumerate(spans):
        merged: list[tuple[float, float]] = []
        for s0, s1 in sorted(line):  # parts that meet (at a vertex) are one piece
            if merged and s0 - merged[-1][1] < _SAME_S_M:
                merged[-1] = (merged[-1][0], max(s1, merged[-1][1]))
            else:
                merged.append((s0, s1))
        kept = []
        for s0, s1 in merged:
            pts = lines[k].points(s0, s1)
            if np.hypot(*np.diff(pts, axis=0).T).sum() >= MIN_TRANSECT_M:
                kept.append((s0, s1))
                points[k, s0] = pts
        pieces.append(kept)
    return pieces, points


def plan_corridor(
    ws: Workspace,
    polyline: NDArray[np.float64],
    camera: CameraCalc,
    options: CorridorOptions,
    *,
    start: NDArray[np.float64] | None = None,
    altitude: Altitude | None = None,
    speed_m_s: float = DEFAULT_SPEED_M_S,
) -> SurveyResult:
    """Plan a corridor scan along ``polyline`` (``(n, 2)`` local metres of ``ws``) in its free space.

    Parameters
    ----------
    ws
        The workspace: every leg and turnaround stays in its free space; the cells are joined
        by its exact shortest routes.
    polyline
        The corridor's centre line, metres (QGC's ``polyline``), at least 2 vertices.
    camera, options
        The camera (spacing across, trigger distance along) and QGC's corridor options.
    start
        Where the vehicle comes from, metres; ``None``: QGC's ``EntryPoint``.
    altitude
        The waypoints' frame and height (default: the camera's distance to the surface).
    speed_m_s
        Ground speed of the flight-time estimate, m/s.

    Returns
    -------
    SurveyResult
        Coverage and photos of the corridor's area within the free space (``angle_deg``: the
        bearing of the polyline's first edge).

    Raises
    ------
    MissionError
        A polyline of fewer than 2 vertices, a corridor wholly in the zones, or a part of it
        that cannot be reached.
    """
    t0 = time.perf_counter()
    xy = np.asarray(polyline, dtype=np.float64).reshape(-1, 2)
    if len(xy) < 2 or not np.isfinite(xy).all():
        raise MissionError("corridor", "its polyline needs at least 2 finite vertices")
    # Lines are laid in QGC's plane (as the survey's) and brought back to ENU metres.
    scale = qgc_scale(ws.frame.lat0)
    q = xy * scale
    centre = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(q, axis=0).T))])
    lines = [
        _Line(offset_polyline(q, o), centre)
        for o in corridor_offsets(options.width_m, camera.spacing_m)
    ]
    area = corridor_area(xy, options.width_m, ws.frame.lat0)
    pieces, points = _clip(lines, scaled(ws.planning_free, scale))
    cells = decompose(pieces)
    if not cells:
        raise MissionError("corridor", "lies wholly in the no-fly zones or outside the fence")

    def piece(
        k: int, s0: float, forward: bool
    ) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        pts = points[k, s0] if forward else points[k, s0][::-1]
        return list(itertools.pairwise(pts))

    e = options.entry_point
    ways = [[cell_transects(c, k ^ e, False, piece) / scale for k in range(4)] for c in cells]
    sweep = Sweep(
        camera.spacing_m,
        options.turnaround_m,
        False,
        camera.trigger_distance_m if options.hover_and_capture else 0.0,
    )
    d = xy[1] - xy[0]
    bearing = math.degrees(math.atan2(d[0], d[1])) % 360.0
    path = route_cells(ws, ways, [len(c) for c in cells], sweep, bearing, start=start)
    if options.photo_at_bends:
        bends = np.where(path.kinds == PointKind.INTERIOR, PointKind.VERTEX_PHOTO, path.kinds)
        path = dataclasses.replace(path, kinds=bends.astype(np.int8))
    return survey_result(
        ws,
        area,
        [path],
        camera,
        options.as_survey(),
        altitude=altitude,
        speed_m_s=speed_m_s,
        t0=t0,
    )


def corridor(
    polyline: Sequence[LatLon],
    camera: CameraCalc,
    options: CorridorOptions,
    zones: Sequence[Ring | GeoCircle] = (),
    *,
    clearance_m: float = DEFAULT_CLEARANCE_M,
    fence: Sequence[Ring] = (),
    start: LatLon | None = None,
    speed_m_s: float = DEFAULT_SPEED_M_S,
) -> SurveyResult:
    """Plan a corridor scan along a polyline around no-fly zones.

    Parameters
    ----------
    polyline
        The corridor's centre line, ``(lat, lon)`` degrees, at least 2 vertices.
    camera
        The camera (:class:`~uav_planner.planning.camera.CameraCalc`).
    options
        The corridor's width and QGC's options (:class:`CorridorOptions`).
    zones
        No-fly zones: polygons of ``(lat, lon)`` or :class:`~uav_planner.mission.GeoCircle`.
    clearance_m
        Distance kept from every zone and from the fence's edge, metres.
    fence
        Inclusion polygons; default: the corridor grown by the turnaround distance and the
        clearance.
    start
        Where the vehicle comes from, ``(lat, lon)``; default: QGC's ``EntryPoint``.
    speed_m_s
        Ground speed for the flight-time estimate, m/s.

    Returns
    -------
    SurveyResult
        The items, photos, coverage, length and flight time; ``path`` and ``photos`` are in
        metres east and north of the polyline's first vertex.

    Raises
    ------
    MissionError
        A bad polyline, zone or value, or a corridor with no free part.
    """
    if len(polyline) < 2:
        raise MissionError(
            "corridor", f"its polyline needs at least 2 vertices, got {len(polyline)}"
        )
    if not (math.isfinite(speed_m_s) and speed_m_s > 0):
        raise MissionError("speed", f"must be > 0 m/s, got {speed_m_s}")
    frame = LocalFrame(float(polyline[0][0]), float(polyline[0][1]))
    xy = frame.to_local(np.asarray(polyline, dtype=np.float64))
    area = corridor_area(xy, options.width_m, frame.lat0)
    ws = geo_workspace(frame, area, zones, clearance_m, fence, options.turnaround_m)
    here = None if start is None else np.asarray(frame.point_to_local(start))
    return plan_corridor(ws, xy, camera, options, start=here, speed_m_s=speed_m_s)
