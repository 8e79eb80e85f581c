"""Exact, JIT-compiled point and segment queries against the free space's boundary.

The free space is a set of polygons with holes; its boundary is a list of straight edges. A point
is free when it is inside by the even-odd rule; a segment is free when its first end is free and it
touches no boundary edge (touching counts as a hit, so "free" is conservative and exact: no
sampling along the segment). A uniform grid of cells, each listing the edges whose (slightly
widened) bounding box meets it, keeps every query to the few edges near it.

These functions take an :class:`EdgeGrid` and are called from numba code (the planning engine) as
well as through the vectorised wrappers in :mod:`uav_planner.geometry.workspace`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray


class EdgeGrid(NamedTuple):
    """Boundary edges bucketed on a uniform grid (all lengths in metres).

    Attributes
    ----------
    edges
        ``(E, 4)`` edges ``x1, y1, x2, y2``.
    origin
        ``(2,)`` lower-left corner of the grid.
    cell
        ``(1,)`` cell side.
    shape
        ``(2,)`` number of cells along x and y.
    cell_start
        ``(nx*ny + 1,)`` offsets into :attr:`cell_edges` (CSR layout), cell index ``iy*nx + ix``.
    cell_edges
        Edge indices per cell.
    ref
        ``(nx*ny, 2)`` a reference point per cell (its centre) ...
    ref_free
        ``(nx*ny,)`` ... and whether that point is free.
    """

    edges: NDArray[np.float64]
    origin: NDArray[np.float64]
    cell: NDArray[np.float64]
    shape: NDArray[np.int64]
    cell_start: NDArray[np.int64]
    cell_edges: NDArray[np.int64]
    ref: NDArray[np.float64]
    ref_free: NDArray[np.bool_]


@njit(cache=True, inline="always")
def _orient(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True)
def segments_touch(
    ax: float, ay: float, bx: float, by: float, cx: float, cy: float, dx: float, dy: float
) -> bool:
    """Whether closed segments AB and CD share at least one point."""
    if max(ax, bx) < min(cx, dx) or max(cx, dx) < min(ax, bx):
        return False
    if max(ay, by) < min(cy, dy) or max(cy, dy) < min(ay, by):
        return False
    d1 = _orient(cx, cy, dx, dy, ax, ay)
    d2 = _orient(cx, cy, dx, dy, bx, by)
    d3 = _orient(ax, ay, bx, by, cx, cy)
    d4 = _orient(ax, ay, bx, by, dx, dy)
    if ((d1 > 0 and d2 < 0) or (d1 < 0 and d2 > 0)) and (
        (d3 > 0 and d4 < 0) or (d3 < 0 and d4 > 0)
    ):
        return True
    # Collinear or end-point contacts: the bounding boxes already overlap on both axes.
    if d1 == 0 and min(cx, dx) <= ax <= max(cx, dx) and min(cy, dy) <= ay <= max(cy, dy):
        return True
    if d2 == 0 and min(cx, dx) <= bx <= max(cx, dx) and min(cy, dy) <= by <= max(cy, dy):
        return True
    if d3 == 0 and min(ax, bx) <= cx <= max(ax, bx) and min(ay, by) <= cy <= max(ay, by):
        return True
    return d4 == 0 and min(ax, bx) <= dx <= max(ax, bx) and min(ay, by) <= dy <= max(ay, by)


@njit(cache=True)
def point_in_edges(edges: NDArray[np.float64], x: float, y: float) -> bool:
    """Even-odd test of a point against all edges (horizontal ray, half-open rule)."""
    inside = False
    for k in range(edges.shape[0]):
        x1, y1, x2, y2 = edges[k, 0], edges[k, 1], edges[k, 2], edges[k, 3]
        if (y1 > y) != (y2 > y):
            xi = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
            if x < xi:
                inside = not inside
    return inside


@njit(cache=True)
def _cell_of(g: EdgeGrid, x: float, y: float) -> int:
    """Index of the cell holding (x, y), or -1 outside the grid."""
    fx = (x - g.origin[0]) / g.cell[0]
    fy = (y - g.origin[1]) / g.cell[0]
    if not (fx >= 0.0 and fy >= 0.0):  # also rejects NaN
        return -1
    ix = int(fx)
    iy = int(fy)
    if ix >= g.shape[0] or iy >= g.shape[1]:
        return -1
    return iy * g.shape[0] + ix


@njit(cache=True)
def point_free(g: EdgeGrid, x: float, y: float) -> bool:
    """Whether (x, y) lies in the free space.

    The cell's reference point has a known status; each boundary edge that the segment from it
    to (x, y) crosses flips the status (half-open rule at vertices, as for a ray).
    """
    c = _cell_of(g, x, y)
    if c < 0:
        return False
    rx = g.ref[c, 0]
    ry = g.ref[c, 1]
    inside = g.ref_free[c]
    for j in range(g.cell_start[c], g.cell_start[c + 1]):
        k = g.cell_edges[j]
        x1, y1, x2, y2 = g.edges[k, 0], g.edges[k, 1], g.edges[k, 2], g.edges[k, 3]
        s1 = _orient(rx, ry, x, y, x1, y1) > 0
        s2 = _orient(rx, ry, x, y, x2, y2) > 0
        if s1 != s2:
            o1 = _orient(x1, y1, x2, y2, rx, ry)
            o2 = _orient(x1, y1, x2, y2, x, y)
            if (o1 > 0) != (o2 > 0):
                inside = not inside
    return inside


@njit(cache=True)
def segment_free(g: EdgeGrid, ax: float, ay: float, bx: float, by: float) -> bool:
    """Whether the closed segment from A to B lies in the free space without touching its boundary.

    Walks the grid cells the segment passes through (Amanatides-Woo) and tests their edges.
    """
    if not point_free(g, ax, ay):
        return False
    if _cell_of(g, bx, by) < 0:
        return False
    cs = g.cell[0]
    ox = g.origin[0]
    oy = g.origin[1]
    nx = g.shape[0]
    ny = g.shape[1]
    ix = min(int((ax - ox) / cs), nx - 1)
    iy = min(int((ay - oy) / cs), ny - 1)
    ex = min(int((bx - ox) / cs), nx - 1)
    ey = min(int((by - oy) / cs), ny - 1)
    dx = bx - ax
    dy = by - ay
    step_x = 1 if dx > 0 else -1
    step_y = 1 if dy > 0 else -1
    inf = math.inf
    if dx > 0:
        t_max_x = (ox + (ix + 1) * cs - ax) / dx
        t_dx = cs / dx
    elif dx < 0:
        t_max_x = (ox + ix * cs - ax) / dx
        t_dx = -cs / dx
    else:
        t_max_x = inf
        t_dx = inf
    if dy > 0:
        t_max_y = (oy + (iy + 1) * cs - ay) / dy
        t_dy = cs / dy
    elif dy < 0:
        t_max_y = (oy + iy * cs - ay) / dy
        t_dy = -cs / dy
    else:
        t_max_y = inf
        t_dy = inf
    for _ in range(nx + ny + 2):
        c = iy * nx + ix
        for j in range(g.cell_start[c], g.cell_start[c + 1]):
            k = g.cell_edges[j]
            if segments_touch(
                ax, ay, bx, by, g.edges[k, 0], g.edges[k, 1], g.edges[k, 2], g.edges[k, 3]
            ):
                return False
        if (ix == ex and iy == ey) or (t_max_x > 1.0 and t_max_y > 1.0):
            break
        if t_max_x < t_max_y:
            ix += step_x
            t_max_x += t_dx
        else:
            iy += step_y
            t_max_y += t_dy
        if ix < 0 or iy < 0 or ix >= nx or iy >= ny:
            break
    return True


@njit(cache=True)
def points_free_many(g: EdgeGrid, pts: NDArray[np.float64]) -> NDArray[np.bool_]:
    """:func:`point_free` over ``(N, 2)`` points."""
    out = np.empty(pts.shape[0], dtype=np.bool_)
    for i in range(pts.shape[0]):
        out[i] = point_free(g, pts[i, 0], pts[i, 1])
    return out


@njit(cache=True)
def segments_free_many(
    g: EdgeGrid, a: NDArray[np.float64], b: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """:func:`segment_free` over ``(N, 2)`` start and end points."""
    out = np.empty(a.shape[0], dtype=np.bool_)
    for i in range(a.shape[0]):
        out[i] = segment_free(g, a[i, 0], a[i, 1], b[i, 0], b[i, 1])
    return out


@njit(cache=True)
def _ref_status(edges: NDArray[np.float64], ref: NDArray[np.float64]) -> NDArray[np.bool_]:
    out = np.empty(ref.shape[0], dtype=np.bool_)
    for i in range(ref.shape[0]):
        out[i] = point_in_edges(edges, ref[i, 0], ref[i, 1])
    return out


def build_edge_grid(
    edges: NDArray[np.float64], bounds: tuple[float, float, float, float]
) -> EdgeGrid:
    """Bucket boundary edges on a grid covering ``bounds`` (xmin, ymin, xmax, ymax), metres."""
    edges = np.ascontiguousarray(edges, dtype=np.float64).reshape(-1, 4)
    xmin, ymin, xmax, ymax = bounds
    side = max(xmax - xmin, ymax - ymin)
    n = int(np.clip(2 * math.sqrt(max(len(edges), 1)), 16, 128))
    cell = side / n * 1.0001 + 1e-9  # a hair larger, so that the max bound falls inside
    pad = 1e-9 * max(side, 1.0)
    ox, oy = xmin - pad, ymin - pad
    nx = max(1, math.ceil((xmax - xmin + 2 * pad) / cell))
    ny = max(1, math.ceil((ymax - ymin + 2 * pad) / cell))
    lo_x = np.floor((np.minimum(edges[:, 0], edges[:, 2]) - pad - ox) / cell).astype(np.int64)
    hi_x = np.floor((np.maximum(edges[:, 0], edges[:, 2]) + pad - ox) / cell).astype(np.int64)
    lo_y = np.floor((np.minimum(edges[:, 1], edges[:, 3]) - pad - oy) / cell).astype(np.int64)
    hi_y = np.floor((np.maximum(edges[:, 1], edges[:, 3]) + pad - oy) / cell).astype(np.int64)
    lo_x, hi_x = np.clip(lo_x, 0, nx - 1), np.clip(hi_x, 0, nx - 1)
    lo_y, hi_y = np.clip(lo_y, 0, ny - 1), np.clip(hi_y, 0, ny - 1)
    buckets: list[list[int]] = [[] for _ in range(nx * ny)]
    for k in range(len(edges)):
        for iy in range(lo_y[k], hi_y[k] + 1):
            for ix in range(lo_x[k], hi_x[k] + 1):
                buckets[iy * nx + ix].append(k)
    counts = np.array([len(b) for b in buckets], dtype=np.int64)
    cell_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    cell_edges = np.array([k for b in buckets for k in b], dtype=np.int64)
    rows, cols = np.divmod(np.arange(nx * ny), nx)
    ref = np.stack([ox + (cols + 0.5) * cell, oy + (rows + 0.5) * cell], axis=1)
    return EdgeGrid(
        edges=edges,
        origin=np.array([ox, oy]),
        cell=np.array([cell]),
        shape=np.array([nx, ny], dtype=np.int64),
        cell_start=cell_start,
        cell_edges=cell_edges,
        ref=ref,
        ref_free=_ref_status(edges, ref),
    )


@njit(cache=True)
def scanline_free(
    edges: NDArray[np.float64], x0: float, y1: float, cell: float, size: int
) -> NDArray[np.bool_]:
    """Even-odd status of every cell centre of a ``size × size`` north-up grid, row by row.

    Row ``r`` is the line ``y = y1 − (r + ½)·cell``; the crossings of the boundary with it (same
    half-open rule as :func:`point_in_edges`) are sorted once, so a whole row costs one pass.
    """
    out = np.zeros((size, size), dtype=np.bool_)
    xs = np.empty(edges.shape[0], dtype=np.float64)
    for r in range(size):
        y = y1 - (r + 0.5) * cell
        m = 0
        for k in range(edges.shape[0]):
            ax, ay, bx, by = edges[k, 0], edges[k, 1], edges[k, 2], edges[k, 3]
            if (ay > y) != (by > y):
                xs[m] = ax + (y - ay) * (bx - ax) / (by - ay)
                m += 1
        row = np.sort(xs[:m])
        j = 0
        for c in range(size):
            x = x0 + (c + 0.5) * cell
            while j < m and row[j] <= x:
                j += 1
            # Crossings strictly right of x: m − j; inside when odd.
            out[r, c] = (m - j) % 2 == 1
    return out
