"""Coverage paths around no-fly zones: a boustrophedon sweep of the free part of a survey area.

The free survey area is the area within the workspace's planning free space (the fence shrunk by
the clearance, minus every zone grown by it). It is swept by QGroundControl's transect lines,
clipped and grouped into cells (:mod:`.sweep`). A cell is flown as a lawnmower (every other
transect reversed), from any of its four corners.

The cells are ordered greedily from the start, each next cell and corner chosen by the length of
the exact shortest route to it (:func:`~.shortest.shortest_path` on the workspace), then improved
by 2-opt and a choice of corners (:mod:`.cell_order`); every leg that the free space does not
hold (a turn around a concave corner, a detour around a small zone, a transit between cells) is
replaced by that shortest route. Turnarounds extend each transect by the turnaround distance as
QGC's do, shortened where the free space ends sooner, so that none enters a zone's clearance.

The sweep angle, when none is given, is chosen by measurement: the candidate angles (every 10°,
and the directions of the area's longest edges) are ranked by an estimate of their path length,
and the best few are planned whole; the shortest route wins.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from ..errors import MissionError
from ..geometry.workspace import Query, Workspace
from .cell_order import orient, two_opt
from .shortest import shortest_path
from .sweep import (
    MIN_TRANSECT_M,
    Cell,
    Lines,
    Parts,
    clip_lines,
    decompose,
    join_gaps,
    joinable_gaps,
    qgc_scale,
    scaled,
    sweep_lines,
)

RUN_TOLERANCE_M = 0.01
"""How close to the free space's edge a shortened turnaround ends, metres (it ends inside)."""

CANDIDATE_STEP_DEG = 10.0
"""Spacing of the candidate sweep angles tried when none is given, degrees."""

PLANNED_CANDIDATES = 3
"""How many of the best-estimated angles are planned whole before one is chosen."""

NEAREST_ENTRIES = 8
"""How many of the nearest cell corners (by straight distance) the greedy order weighs by route."""


class PointKind(IntEnum):
    """What a point of a coverage path is (QGC's ``CoordType``).

    ``INTERIOR`` is a vertex of a polyline transect (a corridor's), flown through;
    ``VERTEX_PHOTO`` one where the camera also takes a photo.
    """

    TURNAROUND = 0
    ENTRY = 1
    EXIT = 2
    HOVER = 3
    TRANSIT = 4
    INTERIOR = 5
    VERTEX_PHOTO = 6


@dataclass(frozen=True)
class CoveragePath:
    """A planned sweep in local metres.

    Attributes
    ----------
    points
        ``(N, 2)`` the points flown in order, metres.
    kinds
        ``(N,)`` the :class:`PointKind` of each point.
    cells
        ``(N,)`` the cell each point belongs to (a transit point: the cell it leads to).
    transects
        ``(T, 2, 2)`` each transect's entry and exit in the order flown, metres; a transect
        along a polyline (a corridor's) is its straight rows, each one's exit the next one's
        entry.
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
class Sweep:
    """What every transect of a sweep is flown with.

    Attributes
    ----------
    spacing_m
        Transect spacing, metres.
    turnaround_m
        QGC's ``TurnAroundDistance``: each transect is extended this far at both ends, less
        where the free space ends sooner, metres.
    alternate
        QGC's ``flyAlternateTransects``.
    hover_every_m
        For hover and capture: a hover point every this many metres along each transect
        (0: none).
    """

    spacing_m: float
    turnaround_m: float = 0.0
    alternate: bool = False
    hover_every_m: float = 0.0


Piece = Callable[[int, float, bool], list[tuple[NDArray[np.float64], NDArray[np.float64]]]]
"""The straight rows ``(entry, exit)`` that fly the span of line ``k`` starting at ``t0``, forward
or backward along the line (one row for a straight line's piece; several for a joined span or
a polyline), metres."""


def cell_transects(cell: Cell, corner: int, alternate: bool, piece: Piece) -> NDArray[np.float64]:
    """``(m, 2, 2)`` the rows of ``cell``'s transects flown from ``corner``.

    Corner bit 0 reverses the order of the lines, bit 1 the direction of the first transect (as
    QGC's corridor ``EntryPoint``); every other transect runs back (a lawnmower).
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
        out += piece(k, t0, forward)
        forward = not forward
    return np.asarray(out, dtype=np.float64).reshape(-1, 2, 2)


def line_piece(lines: Lines, parts: Parts) -> Piece:
    """:data:`Piece` of straight sweep lines: a joined span gives one row per part (:func:`join_gaps`)."""

    def piece(
        k: int, t0: float, forward: bool
    ) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        base = lines.centre + lines.offsets[k] * lines.normal
        segs = parts[k, t0] if forward else [(b, a) for a, b in reversed(parts[k, t0])]
        return [(base + a * lines.direction, base + b * lines.direction) for a, b in segs]

    return piece


def _free_run(
    ws: Workspace, starts: NDArray[np.float64], dirs: NDArray[np.float64], want: float
) -> NDArray[np.float64]:
    """How far each ray ``start + s·dir`` stays free, up to ``want`` metres (``(n,)``).

    Where the whole ray is not free, bisection on the exact segment query finds a free length
    within :data:`RUN_TOLERANCE_M` of the longest (always on the free side).
    """
    if want <= 0 or not len(starts):
        return np.zeros(len(starts))
    run = np.full(len(starts), float(want))
    bad = np.flatnonzero(~_ray_free(ws, starts, dirs, run))
    if len(bad):
        lo, hi = np.zeros(len(bad)), run[bad]
        while float((hi - lo).max()) > RUN_TOLERANCE_M:
            mid = (lo + hi) / 2
            ok = _ray_free(ws, starts[bad], dirs[bad], mid)
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        run[bad] = lo
    return run


def _ray_free(
    ws: Workspace, starts: NDArray[np.float64], dirs: NDArray[np.float64], s: NDArray[np.float64]
) -> NDArray[np.bool_]:
    tips = starts + s[:, None] * dirs
    return ws.segments_free(starts, tips) & ws.points_free(tips)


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
    angle_deg: float,
    sweep: Sweep,
    *,
    start: NDArray[np.float64] | None = None,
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
    angle_deg
        Transect angle, degrees clockwise from north.
    sweep
        Spacing, turnarounds, alternate transects and hover points.
    start
        Where the vehicle comes from (the first cell and corner are the nearest by route);
        ``None``: the first line's first end, as QGC's entry location 0.

    Raises
    ------
    MissionError
        The free area holds no transect, or a cell cannot be reached.
    """
    # Lines are laid and clipped in QGC's plane, and their ends brought back to ENU metres.
    scale = qgc_scale(ws.frame.lat0)
    lines = sweep_lines(scaled(area, scale), angle_deg, sweep.spacing_m)
    pieces = clip_lines(scaled(free, scale), lines)
    spans, parts = join_gaps(pieces, joinable_gaps(ws, pieces, lines, sweep.spacing_m, scale))
    cells = decompose(spans)
    if not cells:
        raise MissionError("survey", "no transect fits in the free part of the survey area")
    piece = line_piece(lines, parts)
    ways = [[cell_transects(c, k, sweep.alternate, piece) / scale for k in range(4)] for c in cells]
    counts = None if sweep.alternate else [len(c) for c in cells]
    return route_cells(ws, ways, counts, sweep, lines.angle_deg, start=start)


def route_cells(
    ws: Workspace,
    ways: list[list[NDArray[np.float64]]],
    line_counts: list[int] | None,
    sweep: Sweep,
    angle_deg: float,
    *,
    start: NDArray[np.float64] | None = None,
) -> CoveragePath:
    """The coverage path of the cells ``ways``: ordered, oriented and joined by shortest routes.

    Parameters
    ----------
    ws
        The workspace: its planning free space holds every leg and turnaround.
    ways
        ``ways[c][k]``: cell ``c``'s ``(m, 2, 2)`` rows flown from corner ``k``
        (:func:`cell_transects`), local metres.
    line_counts
        Each cell's number of lines (for 2-opt's reversals); ``None``: order kept as greedy.
    sweep
        Turnarounds and hover points.
    angle_deg
        The sweep angle recorded on the path, degrees.
    start
        Where the vehicle comes from; ``None``: cell 0 from corner 0.

    Raises
    ------
    MissionError
        A cell cannot be reached.
    """
    router = _Router(ws)
    order: list[tuple[int, int]] = []
    todo = set(range(len(ways)))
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
            # straight distance exceeds the best route found. Where none is reached, a cell not
            # yet flown still comes next (the route to it then says why it cannot be flown).
            best, cost = (int(left[0]), 0), math.inf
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
    greedy = _assemble(ws, router, ways, order, sweep, angle_deg, len(ways))
    better = orient(two_opt(order, ways, start, line_counts), ways, start)
    if better == order:
        return greedy
    improved = _assemble(ws, router, ways, better, sweep, angle_deg, len(ways))
    return improved if improved.length_m < greedy.length_m else greedy


def _assemble(
    ws: Workspace,
    router: _Router,
    ways: list[list[NDArray[np.float64]]],
    order: list[tuple[int, int]],
    sweep: Sweep,
    angle_deg: float,
    cell_count: int,
) -> CoveragePath:
    """Turnarounds, hover points and routed legs around the ordered transects."""
    turnaround_m, hover_every_m = sweep.turnaround_m, sweep.hover_every_m
    transects = np.concatenate([ways[c][k] for c, k in order])
    owner = np.concatenate([np.full(len(ways[c][k]), c) for c, k in order])
    d = transects[:, 1] - transects[:, 0]
    unit = d / np.maximum(np.hypot(*d.T), 1e-12)[:, None]
    # A transect that goes on along the same line after a zone (join_gaps) turns neither
    # before nor after the zone: the route around it joins the two. A polyline transect's rows
    # (one's exit is the next one's entry) fly through their shared vertex, an interior point.
    gap = transects[1:, 0] - transects[:-1, 1]
    chained = np.hypot(*gap.T) < 1e-9
    same = chained | (
        (np.einsum("ij,ij->i", unit[1:], unit[:-1]) > 1 - 1e-9)
        & (np.abs(unit[:-1, 0] * gap[:, 1] - unit[:-1, 1] * gap[:, 0]) < 1e-6)
    )
    goes_on = np.concatenate([same, [False]])
    linked_in = np.concatenate([[False], chained])
    linked_out = np.concatenate([chained, [False]])
    before = np.where(
        np.concatenate([[False], same]), 0.0, _free_run(ws, transects[:, 0], -unit, turnaround_m)
    )
    after = np.where(goes_on, 0.0, _free_run(ws, transects[:, 1], unit, turnaround_m))
    pts: list[NDArray[np.float64]] = []
    kinds: list[int] = []
    cell_of: list[int] = []
    for i, (seg, u) in enumerate(zip(transects, unit, strict=True)):
        row: list[tuple[NDArray[np.float64], PointKind]] = []
        if before[i] > MIN_TRANSECT_M:
            row.append((seg[0] - before[i] * u, PointKind.TURNAROUND))
        if not linked_in[i]:
            row.append((seg[0], PointKind.ENTRY))
        if hover_every_m > 0:
            length = float(np.hypot(*(seg[1] - seg[0])))
            row += [
                (seg[0] + s * u, PointKind.HOVER)
                for s in np.arange(hover_every_m, length, hover_every_m)
            ]
        row.append((seg[1], PointKind.INTERIOR if linked_out[i] else PointKind.EXIT))
        if after[i] > MIN_TRANSECT_M:
            row.append((seg[1] + after[i] * u, PointKind.TURNAROUND))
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
                out_k += [int(PointKind.TRANSIT)] * len(via)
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
        angle_deg,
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
    ws: Workspace, free: BaseGeometry, area: Polygon, angle_deg: float, sweep: Sweep
) -> float:
    """A quick length estimate of a sweep at ``angle_deg``: transects, turns and cell changes.

    ``free`` and ``area`` are in QGC's plane (see :func:`plan_sweep`), as the lines are laid.
    """
    spacing = sweep.spacing_m
    lines = sweep_lines(area, angle_deg, spacing)
    pieces = clip_lines(free, lines)
    joins = joinable_gaps(ws, pieces, lines, spacing, qgc_scale(ws.frame.lat0))
    spans, _ = join_gaps(pieces, joins)
    cells = decompose(spans)
    if not cells:
        return math.inf
    flown = sum(t1 - t0 for c in cells for _, t0, t1 in c)
    turns = sum(len(c) - 1 for c in cells) * (spacing + 2 * sweep.turnaround_m)
    xmin, ymin, xmax, ymax = free.bounds
    return flown + turns + (len(cells) - 1) * math.hypot(xmax - xmin, ymax - ymin) / 2


def best_sweep(
    ws: Workspace,
    free: BaseGeometry,
    area: Polygon,
    sweep: Sweep,
    *,
    start: NDArray[np.float64] | None = None,
) -> CoveragePath:
    """The shortest of the sweeps at the best-estimated candidate angles (see the module)."""
    scale = qgc_scale(ws.frame.lat0)
    q_free, q_area = scaled(free, scale), scaled(area, scale)
    ranked = sorted(candidate_angles(area), key=lambda a: estimate_m(ws, q_free, q_area, a, sweep))
    paths = [plan_sweep(ws, free, area, a, sweep, start=start) for a in ranked[:PLANNED_CANDIDATES]]
    return min(paths, key=lambda p: p.length_m)
