"""Coverage paths around no-fly zones: a boustrophedon sweep of the free part of a survey area.

The free survey area is the area within the workspace's planning free space (the fence shrunk by
the clearance, minus every zone grown by it). It is swept by parallel transects, as
QGroundControl's survey sweeps its polygon (``SurveyComplexItem.cc``): lines at the survey angle
from north (clockwise, degrees), ``spacing`` apart, laid from the centre of the area's bounding
box exactly as QGC lays them, so that an area without zones gets QGC's own transects.

Each line is clipped to the free area, which cuts it at every zone. The pieces are grouped into
cells by a boustrophedon decomposition at transect resolution (Choset, "Coverage path planning:
the boustrophedon cellular decomposition", 2000): consecutive lines stay in one cell while each
piece overlaps exactly one piece of the next line and no other piece overlaps it; where a zone
splits a line or two pieces merge, cells end and new ones begin. A cell is flown as a lawnmower
(every other transect reversed), from any of its four corners.

The cells are ordered greedily from the start, each next cell and corner chosen by the length of
the exact shortest route to it (:func:`~.shortest.shortest_path` on the workspace), and every leg
that the free space does not hold (a turn around a concave corner, a transit between cells) is
replaced by that shortest route. Turnarounds extend each transect by the turnaround distance as
QGC's do, shortened where the free space ends sooner, so that none enters a zone's clearance.

The sweep angle, when none is given, is chosen by measurement: the candidate angles (every 10°,
and the directions of the area's longest edges) are ranked by an estimate of their path length,
and the best few are planned whole; the shortest route wins.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from ..errors import MissionError
from ..geometry.workspace import Query, Workspace
from .cell_order import orient, two_opt
from .shortest import shortest_path

INSET_M = 0.05
"""Transect ends are moved this far inside the free area, metres, so that every point the route
stops at is strictly inside the planners' free space (a shortest route can start there)."""

MIN_TRANSECT_M = 0.5
"""Pieces of a line shorter than this, metres, are not flown (a line grazing a zone's corner)."""

CANDIDATE_STEP_DEG = 10.0
"""Spacing of the candidate sweep angles tried when none is given, degrees."""

PLANNED_CANDIDATES = 3
"""How many of the best-estimated angles are planned whole before one is chosen."""

JOIN_GAP_SPACINGS = 4.0
"""Pieces of a line less than this many spacings apart are flown as one transect around the zone
between them (:func:`join_gaps`); farther apart, the zone splits the sweep into cells."""

QGC_EARTH_RADIUS_M = 6371000.0
"""The sphere QGroundControl's tangent plane (``QGCGeo::convertGeoToNed``) is drawn on, metres."""

NEAREST_ENTRIES = 8
"""How many of the nearest cell corners (by straight distance) the greedy order weighs by route."""


class Kind(IntEnum):
    """What a point of a coverage path is (QGC's ``CoordType``)."""

    TURNAROUND = 0
    ENTRY = 1
    EXIT = 2
    HOVER = 3
    TRANSIT = 4


@dataclass(frozen=True)
class CoveragePath:
    """A planned sweep in local metres.

    Attributes
    ----------
    points
        ``(N, 2)`` the points flown in order, metres.
    kinds
        ``(N,)`` the :class:`Kind` of each point.
    cells
        ``(N,)`` the cell each point belongs to (a transit point: the cell it leads to).
    transects
        ``(T, 2, 2)`` each transect's entry and exit in the order flown, metres.
    angle_deg
        The sweep angle, degrees clockwise from north (0: north–south transects).
    cell_count
        Number of cells of the decomposition.
    """

    points: NDArray[np.float64]
    kinds: NDArray[np.int8]
    cells: NDArray[np.int64]
    transects: NDArray[np.float64]
    angle_deg: float
    cell_count: int

    @property
    def length_m(self) -> float:
        """Length of the path, metres."""
        return float(np.hypot(*np.diff(self.points, axis=0).T).sum()) if len(self.points) else 0.0


@dataclass(frozen=True)
class _Lines:
    """The family of sweep lines at one angle: ``centre + offset·normal + t·direction``."""

    centre: NDArray[np.float64]
    direction: NDArray[np.float64]
    normal: NDArray[np.float64]
    offsets: NDArray[np.float64]
    angle_deg: float


Cell = list[tuple[int, float, float]]
"""A cell: its pieces ``(line index, t0, t1)`` in line order, ``t0 < t1`` along the direction."""


def qgc_scale(lat_deg: float) -> NDArray[np.float64]:
    """``(2,)`` east and north factors from WGS84 ENU metres to QGC's tangent-plane metres.

    QGC lays transects on a sphere of :data:`QGC_EARTH_RADIUS_M`; the ENU frame is on the WGS84
    ellipsoid, whose radii of curvature (prime vertical N, meridian M) differ from it by up to
    0.5 %. Scaling by ``(R/N, R/M)`` puts the lines where QGC's are, to a few centimetres.
    """
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    w = 1 - e2 * math.sin(math.radians(lat_deg)) ** 2
    n = a / math.sqrt(w)
    m = a * (1 - e2) / w**1.5
    return np.array([QGC_EARTH_RADIUS_M / n, QGC_EARTH_RADIUS_M / m])


def sweep_lines(area: Polygon, angle_deg: float, spacing_m: float) -> _Lines:
    """The lines QGroundControl lays over ``area`` (metres) at ``angle_deg``, ``spacing_m`` apart.

    As ``SurveyComplexItem::_rebuildTransectsPhase1``: the angle is clamped to [−90, 90], lines
    start ``(max(width, height) + 2000) / 2`` metres before the centre of the bounding box and
    step by the spacing; only those that cross the area are kept.
    """
    a = float(angle_deg)
    a = a - 180.0 if a > 90.0 else a + 180.0 if a < -90.0 else a
    xmin, ymin, xmax, ymax = area.bounds
    centre = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2])
    half = (max(xmax - xmin, ymax - ymin) + 2000.0) / 2
    r = math.radians(a)
    direction = np.array([math.sin(r), math.cos(r)])
    normal = np.array([math.cos(r), -math.sin(r)])
    steps = np.arange(math.ceil(2 * half / spacing_m) + 1)
    offsets = -half + steps * spacing_m
    offsets = offsets[offsets < half]
    u = (np.asarray(area.exterior.coords) - centre) @ normal
    keep = (offsets > u.min()) & (offsets < u.max())
    if not keep.any():  # narrower than one spacing: QGC's single line through the centre
        offsets, keep = np.zeros(1), np.ones(1, dtype=bool)
    return _Lines(centre, direction, normal, offsets[keep], a)


def clip_lines(free: BaseGeometry, lines: _Lines) -> list[list[tuple[float, float]]]:
    """Each line's pieces inside ``free`` as ``(t0, t1)`` along its direction, sorted, metres.

    Exact and vectorised: every boundary edge of ``free`` (all rings of all its polygons) is
    crossed with every line, and the crossings along a line alternate in and out (the even–odd
    rule; an edge counts for the lines in ``[u_a, u_b)`` of its ends, so a vertex on a line is
    counted once).
    """
    rings = shapely.get_rings(shapely.get_parts(free))
    coords, which = shapely.get_coordinates(rings, return_index=True)
    same = which[1:] == which[:-1]
    a, b = coords[:-1][same], coords[1:][same]
    ua = (a - lines.centre) @ lines.normal
    ub = (b - lines.centre) @ lines.normal
    ta = (a - lines.centre) @ lines.direction
    tb = (b - lines.centre) @ lines.direction
    u = lines.offsets[:, None]
    cross = (np.minimum(ua, ub) <= u) & (u < np.maximum(ua, ub))
    k, e = np.nonzero(cross)
    t = ta[e] + (tb[e] - ta[e]) * (lines.offsets[k] - ua[e]) / (ub[e] - ua[e])
    order = np.lexsort((t, k))
    k, t = k[order], t[order]
    out: list[list[tuple[float, float]]] = [[] for _ in range(len(lines.offsets))]
    starts = np.searchsorted(k, np.arange(len(lines.offsets) + 1))
    for line in range(len(lines.offsets)):
        ts = t[starts[line] : starts[line + 1]]
        for t0, t1 in zip(ts[0::2], ts[1::2], strict=False):
            if t1 - t0 >= MIN_TRANSECT_M + 2 * INSET_M:
                out[line].append((float(t0) + INSET_M, float(t1) - INSET_M))
    return out


def decompose(pieces: list[list[tuple[float, float]]]) -> list[Cell]:
    """Boustrophedon cells of the clipped lines (see the module's description)."""
    cells: list[Cell] = []
    prev_cell: list[int] = []
    for k, segs in enumerate(pieces):
        prev = pieces[k - 1] if k else []
        touch = [[i for i, p in enumerate(prev) if min(p[1], s[1]) > max(p[0], s[0])] for s in segs]
        back = [sum(i in t for t in touch) for i in range(len(prev))]
        mine: list[int] = []
        for j, s in enumerate(segs):
            if len(touch[j]) == 1 and back[touch[j][0]] == 1:
                c = prev_cell[touch[j][0]]
            else:
                c = len(cells)
                cells.append([])
            cells[c].append((k, s[0], s[1]))
            mine.append(c)
        prev_cell = mine
    return cells


def _scaled(geom: BaseGeometry, scale: NDArray[np.float64]) -> Any:
    return shapely.transform(geom, lambda xy: xy * scale)


Parts = dict[tuple[int, float], list[tuple[float, float]]]
"""The pieces of each joined span, by ``(line index, t0)`` of the span."""


def join_gaps(
    pieces: list[list[tuple[float, float]]], joinable: set[tuple[int, float]]
) -> tuple[list[list[tuple[float, float]]], Parts]:
    """Spans of each line's pieces joined across the gaps of ``joinable``, and their pieces.

    ``joinable`` holds ``(line index, t)`` of the end of each piece whose gap to the next piece
    is flown around (see :func:`joinable_gaps`): a zone that cuts a line over a short stretch (a
    mast, a tree, a small building) is then flown around on the line's transect, by the
    shortest route, rather than splitting the sweep into cells on both sides of it.
    """
    spans: list[list[tuple[float, float]]] = []
    parts: Parts = {}
    for k, segs in enumerate(pieces):
        line: list[tuple[float, float]] = []
        for seg in segs:
            if line and (k, line[-1][1]) in joinable:
                t0 = line[-1][0]
                line[-1] = (t0, seg[1])
                parts[k, t0].append(seg)
            else:
                line.append(seg)
                parts[k, seg[0]] = [seg]
        spans.append(line)
    return spans, parts


def joinable_gaps(
    ws: Workspace,
    pieces: list[list[tuple[float, float]]],
    lines: _Lines,
    spacing_m: float,
    scale: NDArray[np.float64],
) -> set[tuple[int, float]]:
    """The gaps between pieces of a line that a short detour flies around.

    A gap is shorter than :data:`JOIN_GAP_SPACINGS` spacings, and a detour beside it is free: out
    square from the gap's first end by half a spacing, one or two (on either side), along the
    line past the gap and back to its other end. The zone in the gap is then small, and the
    route around it (the shortest, which is no longer) stays near the line; a zone that the line
    crosses at a slant over a long stretch (a strip) is not joined.
    """
    gaps = [
        (k, a[1], b[0])
        for k, segs in enumerate(pieces)
        for a, b in itertools.pairwise(segs)
        if b[0] - a[1] < JOIN_GAP_SPACINGS * spacing_m
    ]
    if not gaps:
        return set()
    k = np.asarray([g[0] for g in gaps])
    t = np.asarray([g[1:] for g in gaps])
    base = lines.centre + lines.offsets[k, None] * lines.normal
    ok = np.zeros(len(gaps), dtype=bool)
    ends = [(base + t[:, i : i + 1] * lines.direction) / scale for i in (0, 1)]
    for d in (0.5, -0.5, 1.0, -1.0, 2.0, -2.0):
        side = d * spacing_m * lines.normal / scale
        a, b = ends[0] + side, ends[1] + side
        ok |= ws.segments_free(ends[0], a) & ws.segments_free(a, b) & ws.segments_free(b, ends[1])
    return {(g[0], g[1]) for g, good in zip(gaps, ok, strict=True) if good}


def _cell_transects(
    cell: Cell, lines: _Lines, corner: int, alternate: bool, parts: Parts
) -> NDArray[np.float64]:
    """``(m, 2, 2)`` the entry and exit of each transect of ``cell`` flown from ``corner``.

    Corner bit 0 reverses the order of the lines, bit 1 the direction of the first transect. A
    line's span gives one transect per piece (:func:`join_gaps`), in the order flown.
    """
    order = list(range(len(cell)))
    if alternate:  # QGC's flyAlternateTransects: every other line out, the rest back
        order = order[0::2] + order[1::2][::-1]
    if corner & 1:
        order = order[::-1]
    out: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
    forward = not corner & 2
    for i in order:
        k, t0, _ = cell[i]
        base = lines.centre + lines.offsets[k] * lines.normal
        segs = parts[k, t0] if forward else [(b, a) for a, b in reversed(parts[k, t0])]
        out += [(base + a * lines.direction, base + b * lines.direction) for a, b in segs]
        forward = not forward
    return np.asarray(out, dtype=np.float64).reshape(-1, 2, 2)


def _free_run(
    ws: Workspace, starts: NDArray[np.float64], dirs: NDArray[np.float64], want: float
) -> NDArray[np.float64]:
    """How far each ray ``start + s·dir`` stays free, up to ``want`` metres (``(n,)``)."""
    if want <= 0 or not len(starts):
        return np.zeros(len(starts))
    tips = starts + want * dirs
    run = np.full(len(starts), want)
    bad = np.flatnonzero(~ws.segments_free(starts, tips) | ~ws.points_free(tips))
    if len(bad):
        rays = shapely.linestrings(np.stack([starts[bad], tips[bad]], axis=1))
        cut = shapely.intersection(rays, ws.planning_free)
        for i, geom in zip(bad, cut, strict=True):
            first = [
                g
                for g in shapely.get_parts(geom)
                if g.geom_type == "LineString" and g.distance(shapely.points(starts[i])) < 1e-6
            ]
            run[i] = max(first[0].length - INSET_M, 0.0) if first else 0.0
    return run


class _Router:
    """Exact shortest routes in the workspace, with straight legs checked first."""

    def __init__(self, ws: Workspace) -> None:
        self.ws = ws

    def length(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
        if self.ws.segments_free(a[None], b[None])[0]:
            return float(np.hypot(*(b - a)))
        return shortest_path(self.ws, Query(a, b))[0]

    def via(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        """The corners of the shortest route ``a → b`` between them (``(k, 2)``)."""
        length, path = shortest_path(self.ws, Query(a, b))
        if not math.isfinite(length):
            raise MissionError(
                "survey",
                f"no route in the free space reaches the survey point {self.ws.describe(b)}",
                "move the zones apart or lower the clearance",
            )
        return path[1:-1]


def plan_sweep(
    ws: Workspace,
    free: BaseGeometry,
    area: Polygon,
    spacing_m: float,
    angle_deg: float,
    *,
    turnaround_m: float,
    alternate: bool = False,
    start: NDArray[np.float64] | None = None,
    hover_every_m: float = 0.0,
) -> CoveragePath:
    """The coverage path of ``free`` (inside ``area``) at one angle, local metres.

    Parameters
    ----------
    ws
        The workspace: its planning free space holds every leg and turnaround.
    free
        The free survey area (``area`` within the planning free space), metres.
    area
        The survey polygon whose bounding box anchors the lines (as QGC's), metres.
    spacing_m, angle_deg
        Transect spacing (metres) and angle (degrees clockwise from north).
    turnaround_m
        QGC's ``TurnAroundDistance``: each transect is extended this far at both ends, less
        where the free space ends sooner, metres.
    alternate
        QGC's ``flyAlternateTransects``.
    start
        Where the vehicle comes from (the first cell and corner are the nearest by route);
        ``None``: the first line's first end, as QGC's entry location 0.
    hover_every_m
        For hover and capture: a hover point every this many metres along each transect
        (0: none).

    Raises
    ------
    MissionError
        The free area holds no transect, or a cell cannot be reached.
    """
    # Lines are laid and clipped in QGC's plane, and their ends brought back to ENU metres.
    scale = qgc_scale(ws.frame.lat0)
    lines = sweep_lines(_scaled(area, scale), angle_deg, spacing_m)
    pieces = clip_lines(_scaled(free, scale), lines)
    spans, parts = join_gaps(pieces, joinable_gaps(ws, pieces, lines, spacing_m, scale))
    cells = decompose(spans)
    if not cells:
        raise MissionError("survey", "no transect fits in the free part of the survey area")
    router = _Router(ws)
    ways = [
        [_cell_transects(c, lines, k, alternate, parts) / scale for k in range(4)] for c in cells
    ]
    order: list[tuple[int, int]] = []
    todo = set(range(len(cells)))
    here = start
    entries = np.asarray([[w[0, 0] for w in cell] for cell in ways])  # (cells, 4, 2)
    while todo:
        if here is None:
            best = (0, 0)
        else:
            left = np.fromiter(todo, dtype=np.int64)
            gap = np.hypot(*(entries[left] - here).transpose(2, 0, 1))
            near = np.argsort(gap, axis=None)[:NEAREST_ENTRIES]
            # A route is never shorter than the straight line: stop at the first entry whose
            # straight distance exceeds the best route found.
            best, cost = (0, 0), math.inf
            for i in near:
                if gap.flat[i] >= cost:
                    break
                c, k = int(left[i // 4]), int(i % 4)
                length = router.length(here, ways[c][k][0, 0])
                if length < cost:
                    best, cost = (c, k), length
        order.append(best)
        todo.discard(best[0])
        here = ways[best[0]][best[1]][-1, 1]
    greedy = _assemble(ws, router, ways, order, lines, turnaround_m, hover_every_m, len(cells))
    counts = None if alternate else [len(c) for c in cells]
    better = orient(two_opt(order, ways, start, counts), ways, start)
    if better == order:
        return greedy
    improved = _assemble(ws, router, ways, better, lines, turnaround_m, hover_every_m, len(cells))
    return improved if improved.length_m < greedy.length_m else greedy


def _assemble(
    ws: Workspace,
    router: _Router,
    ways: list[list[NDArray[np.float64]]],
    order: list[tuple[int, int]],
    lines: _Lines,
    turnaround_m: float,
    hover_every_m: float,
    cell_count: int,
) -> CoveragePath:
    """Turnarounds, hover points and routed legs around the ordered transects."""
    transects = np.concatenate([ways[c][k] for c, k in order])
    owner = np.concatenate([np.full(len(ways[c][k]), c) for c, k in order])
    d = transects[:, 1] - transects[:, 0]
    unit = d / np.maximum(np.hypot(*d.T), 1e-12)[:, None]
    # A transect that goes on along the same line after a zone (join_gaps) turns neither
    # before nor after the zone: the route around it joins the two.
    gap = transects[1:, 0] - transects[:-1, 1]
    same = (np.einsum("ij,ij->i", unit[1:], unit[:-1]) > 1 - 1e-9) & (
        np.abs(unit[:-1, 0] * gap[:, 1] - unit[:-1, 1] * gap[:, 0]) < 1e-6
    )
    goes_on = np.concatenate([same, [False]])
    before = np.where(
        np.concatenate([[False], same]), 0.0, _free_run(ws, transects[:, 0], -unit, turnaround_m)
    )
    after = np.where(goes_on, 0.0, _free_run(ws, transects[:, 1], unit, turnaround_m))
    pts: list[NDArray[np.float64]] = []
    kinds: list[int] = []
    cell_of: list[int] = []
    for i, (seg, u) in enumerate(zip(transects, unit, strict=True)):
        row: list[tuple[NDArray[np.float64], Kind]] = []
        if before[i] > MIN_TRANSECT_M:
            row.append((seg[0] - before[i] * u, Kind.TURNAROUND))
        row.append((seg[0], Kind.ENTRY))
        if hover_every_m > 0:
            length = float(np.hypot(*(seg[1] - seg[0])))
            row += [
                (seg[0] + s * u, Kind.HOVER)
                for s in np.arange(hover_every_m, length, hover_every_m)
            ]
        row.append((seg[1], Kind.EXIT))
        if after[i] > MIN_TRANSECT_M:
            row.append((seg[1] + after[i] * u, Kind.TURNAROUND))
        for p, kind in row:
            pts.append(p)
            kinds.append(int(kind))
            cell_of.append(int(owner[i]))
    points = np.asarray(pts)
    # Legs the free space does not hold become shortest routes (turns, transits between cells).
    ok = ws.segments_free(points[:-1], points[1:])
    if not ok.all():
        out_p: list[NDArray[np.float64]] = [points[:1]]
        out_k, out_c = [kinds[0]], [cell_of[0]]
        for i in range(1, len(points)):
            if not ok[i - 1]:
                via = router.via(points[i - 1], points[i])
                out_p.append(via)
                out_k += [int(Kind.TRANSIT)] * len(via)
                out_c += [cell_of[i]] * len(via)
            out_p.append(points[i : i + 1])
            out_k.append(kinds[i])
            out_c.append(cell_of[i])
        points, kinds, cell_of = np.concatenate(out_p), out_k, out_c
    return CoveragePath(
        points,
        np.asarray(kinds, dtype=np.int8),
        np.asarray(cell_of, dtype=np.int64),
        transects,
        lines.angle_deg,
        cell_count,
    )


def candidate_angles(area: Polygon) -> list[float]:
    """The sweep angles tried when none is given: every 10° and the longest edges' directions."""
    xy = np.asarray(area.exterior.coords)
    edge = np.diff(xy, axis=0)
    length = np.hypot(*edge.T)
    longest = np.argsort(length)[::-1][:4]
    along = [math.degrees(math.atan2(edge[i, 0], edge[i, 1])) % 180.0 for i in longest]
    grid = list(np.arange(0.0, 180.0, CANDIDATE_STEP_DEG))
    return sorted({round(float(a), 6) % 180.0 for a in grid + along})


def estimate_m(
    ws: Workspace,
    free: BaseGeometry,
    area: Polygon,
    spacing_m: float,
    angle_deg: float,
    turnaround_m: float,
) -> float:
    """A quick length estimate of a sweep at ``angle_deg``: transects, turns and cell changes.

    ``free`` and ``area`` are in QGC's plane (see :func:`plan_sweep`), as the lines are laid.
    """
    lines = sweep_lines(area, angle_deg, spacing_m)
    pieces = clip_lines(free, lines)
    joins = joinable_gaps(ws, pieces, lines, spacing_m, qgc_scale(ws.frame.lat0))
    spans, _ = join_gaps(pieces, joins)
    cells = decompose(spans)
    if not cells:
        return math.inf
    flown = sum(t1 - t0 for c in cells for _, t0, t1 in c)
    turns = sum(len(c) - 1 for c in cells) * (spacing_m + 2 * turnaround_m)
    xmin, ymin, xmax, ymax = free.bounds
    return flown + turns + (len(cells) - 1) * math.hypot(xmax - xmin, ymax - ymin) / 2


def best_sweep(
    ws: Workspace,
    free: BaseGeometry,
    area: Polygon,
    spacing_m: float,
    *,
    turnaround_m: float,
    alternate: bool = False,
    start: NDArray[np.float64] | None = None,
    hover_every_m: float = 0.0,
) -> CoveragePath:
    """The shortest of the sweeps at the best-estimated candidate angles (see the module)."""
    angles = candidate_angles(area)
    scale = qgc_scale(ws.frame.lat0)
    q_free, q_area = _scaled(free, scale), _scaled(area, scale)
    ranked = sorted(
        angles, key=lambda a: estimate_m(ws, q_free, q_area, spacing_m, a, turnaround_m)
    )
    paths = [
        plan_sweep(
            ws,
            free,
            area,
            spacing_m,
            a,
            turnaround_m=turnaround_m,
            alternate=alternate,
            start=start,
            hover_every_m=hover_every_m,
        )
        for a in ranked[:PLANNED_CANDIDATES]
    ]
    return min(paths, key=lambda p: p.length_m)
