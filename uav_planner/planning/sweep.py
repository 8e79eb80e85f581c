"""Sweep lines and cells: QGroundControl's transect lines, clipped to the free area and grouped.

Lines at the survey angle from north (clockwise, degrees), ``spacing`` apart, are laid from the
centre of the area's bounding box exactly as QGroundControl's survey lays them
(``SurveyComplexItem.cc``), in QGC's tangent plane (:func:`qgc_scale`), so that an area without
zones gets QGC's own transects. Each line is clipped to the free area (:func:`clip_lines`),
which cuts it at every zone; short gaps that a small detour flies around are joined
(:func:`join_gaps`), and the spans are grouped into cells by a boustrophedon decomposition at
transect resolution (:func:`decompose`; Choset, "Coverage path planning: the boustrophedon
cellular decomposition", 2000): consecutive lines stay in one cell while each span overlaps
exactly one span of the next line and no other span overlaps it; where a zone splits a line or
two spans merge, cells end and new ones begin.

Positions along a line are ``t`` (metres along its direction from the centre's foot); a line is
``centre + offset·normal + t·direction``.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from ..geometry.workspace import Workspace

INSET_M = 0.05
"""Transect ends are moved this far inside the free area, metres, so that every point the route
stops at is strictly inside the planners' free space (a shortest route can start there)."""

MIN_TRANSECT_M = 0.5
"""Pieces of a line shorter than this, metres, are not flown (a line grazing a zone's corner)."""

JOIN_GAP_SPACINGS = 4.0
"""Pieces of a line less than this many spacings apart are flown as one transect around the zone
between them (:func:`join_gaps`); farther apart, the zone splits the sweep into cells."""

QGC_EARTH_RADIUS_M = 6371000.0
"""The sphere QGroundControl's tangent plane (``QGCGeo::convertGeoToNed``) is drawn on, metres."""


@dataclass(frozen=True)
class Lines:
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


def sweep_lines(area: Polygon, angle_deg: float, spacing_m: float) -> Lines:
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
    return Lines(centre, direction, normal, offsets[keep], a)


def clip_lines(free: BaseGeometry, lines: Lines) -> list[list[tuple[float, float]]]:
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


def scaled(geom: BaseGeometry, scale: NDArray[np.float64]) -> Any:
    """``geom`` with its coordinates multiplied by ``scale`` (``(2,)``, e.g. :func:`qgc_scale`)."""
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
    lines: Lines,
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
