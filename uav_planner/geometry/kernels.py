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

    Each cell lists the edges whose (slightly widened) bounding box meets it, in a block of a
    shared pool with room to spare, so that edges can be added and removed cell by cell
    (:func:`insert_edges`, :func:`remove_edges`) without rebuilding the grid.

    Attributes
    ----------
    edges
        ``(capacity, 4)`` edges ``x1, y1, x2, y2``; rows not listed in any cell are unused.
    edge_cells
        ``(capacity, 4)`` each edge's cell range ``ix_lo, iy_lo, ix_hi, iy_hi``.
    origin
        ``(2,)`` lower-left corner of the grid.
    cell
        ``(1,)`` cell side.
    shape
        ``(2,)`` number of cells along x and y.
    cell_start, cell_len, cell_cap
        ``(nx*ny,)`` where each cell's block of :attr:`pool` starts, how many edge indices it
        holds and how many it has room for; cell index ``iy*nx + ix``.
    pool
        Edge indices, cell block by cell block.
    ref
        ``(nx*ny, 2)`` a reference point per cell (its centre) ...
    ref_free
        ``(nx*ny,)`` ... and whether that point is free.
    """

    edges: NDArray[np.float64]
    edge_cells: NDArray[np.int64]
    origin: NDArray[np.float64]
    cell: NDArray[np.float64]
    shape: NDArray[np.int64]
    cell_start: NDArray[np.int64]
    cell_len: NDArray[np.int64]
    cell_cap: NDArray[np.int64]
    pool: NDArray[np.int64]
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
    for j in range(g.cell_start[c], g.cell_start[c] + g.cell_len[c]):
        k = g.pool[j]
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
        for j in range(g.cell_start[c], g.cell_start[c] + g.cell_len[c]):
            k = g.pool[j]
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


def edge_cell_ranges(
    edges: NDArray[np.float64],
    origin: NDArray[np.float64],
    cell: float,
    shape: NDArray[np.int64],
) -> NDArray[np.int64]:
    """``(E, 4)`` cell ranges ``ix_lo, iy_lo, ix_hi, iy_hi`` of edges (bounding box widened a hair)."""
    e = np.asarray(edges, dtype=np.float64).reshape(-1, 4)
    pad = 1e-9 * max(float(shape.max()) * cell, 1.0)
    lo = np.stack([np.minimum(e[:, 0], e[:, 2]), np.minimum(e[:, 1], e[:, 3])], 1) - pad
    hi = np.stack([np.maximum(e[:, 0], e[:, 2]), np.maximum(e[:, 1], e[:, 3])], 1) + pad
    lo_c = np.clip(np.floor((lo - origin) / cell), 0, shape - 1).astype(np.int64)
    hi_c = np.clip(np.floor((hi - origin) / cell), 0, shape - 1).astype(np.int64)
    return np.ascontiguousarray(np.hstack([lo_c, hi_c]))


def build_edge_grid(
    edges: NDArray[np.float64], bounds: tuple[float, float, float, float]
) -> EdgeGrid:
    """Bucket boundary edges on a grid covering ``bounds`` (xmin, ymin, xmax, ymax), metres.

    The edges must be the whole boundary of a region inside ``bounds``: each cell's reference
    status is found by walking the rows from outside the grid, counting boundary crossings.
    """
    edges = np.ascontiguousarray(edges, dtype=np.float64).reshape(-1, 4)
    xmin, ymin, xmax, ymax = bounds
    side = max(xmax - xmin, ymax - ymin)
    n = int(np.clip(2 * math.sqrt(max(len(edges), 1)), 16, 128))
    cell = side / n * 1.0001 + 1e-9  # a hair larger, so that the max bound falls inside
    pad = 1e-9 * max(side, 1.0)
    ox, oy = xmin - pad, ymin - pad
    nx = max(1, math.ceil((xmax - xmin + 2 * pad) / cell))
    ny = max(1, math.ceil((ymax - ymin + 2 * pad) / cell))
    origin = np.array([ox, oy])
    shape = np.array([nx, ny], dtype=np.int64)
    ranges = edge_cell_ranges(edges, origin, cell, shape)
    # Every (edge, cell) pair, sorted by cell: a CSR layout, then room to spare in each block.
    wx = ranges[:, 2] - ranges[:, 0] + 1
    wy = ranges[:, 3] - ranges[:, 1] + 1
    per_edge = wx * wy
    k = np.repeat(np.arange(len(edges)), per_edge)
    local = np.arange(len(k)) - np.repeat(np.cumsum(per_edge) - per_edge, per_edge)
    cx = ranges[k, 0] + local % wx[k]
    cy = ranges[k, 1] + local // wx[k]
    cells = cy * nx + cx
    order = np.argsort(cells, kind="stable")
    counts = np.bincount(cells, minlength=nx * ny).astype(np.int64)
    cap = counts + np.maximum(4, counts // 2)
    start = np.concatenate([[0], np.cumsum(cap)[:-1]]).astype(np.int64)
    pool = np.full(int(cap.sum()) * 2, -1, dtype=np.int64)
    rank = np.arange(len(k)) - np.repeat(np.cumsum(counts) - counts, counts)
    pool[start[cells[order]] + rank] = k[order]
    rows, cols = np.divmod(np.arange(nx * ny), nx)
    ref = np.stack([ox + (cols + 0.5) * cell, oy + (rows + 0.5) * cell], axis=1)
    grid = EdgeGrid(
        edges=edges,
        edge_cells=ranges,
        origin=origin,
        cell=np.array([cell]),
        shape=shape,
        cell_start=start,
        cell_len=counts,
        cell_cap=cap,
        pool=pool,
        ref=ref,
        ref_free=np.zeros(nx * ny, dtype=np.bool_),
    )
    update_ref_status(grid, 0, 0, nx - 1, ny - 1)
    return grid


@njit(cache=True)
def _crossings(
    g: EdgeGrid, c: int, ax: float, ay: float, bx: float, by: float, skip_lo_x: int
) -> int:
    """Boundary edges of cell ``c`` that the segment A→B crosses (the rule of :func:`point_free`).

    Edges whose cell range starts at or left of column ``skip_lo_x`` are left out.
    """
    n = 0
    for j in range(g.cell_start[c], g.cell_start[c] + g.cell_len[c]):
        k = g.pool[j]
        if g.edge_cells[k, 0] <= skip_lo_x:
            continue
        x1, y1, x2, y2 = g.edges[k, 0], g.edges[k, 1], g.edges[k, 2], g.edges[k, 3]
        s1 = _orient(ax, ay, bx, by, x1, y1) > 0
        s2 = _orient(ax, ay, bx, by, x2, y2) > 0
        if s1 != s2:
            o1 = _orient(x1, y1, x2, y2, ax, ay)
            o2 = _orient(x1, y1, x2, y2, bx, by)
            if (o1 > 0) != (o2 > 0):
                n += 1
    return n


@njit(cache=True)
def update_ref_status(g: EdgeGrid, ix0: int, iy0: int, ix1: int, iy1: int) -> None:
    """Recompute the reference status of cells ``ix0..ix1`` × ``iy0..iy1`` (inclusive).

    Along each row, the status is carried from the cell left of the range (or from a point left
    of the grid, which is outside) to each reference point in turn, flipped by every boundary
    edge crossed on the way. The step between two neighbouring centres lies in those two cells,
    so only their edges are tested (an edge listed in both counts once).
    """
    nx = g.shape[0]
    cs = g.cell[0]
    for iy in range(iy0, iy1 + 1):
        y = g.ref[iy * nx, 1]
        if ix0 > 0:
            inside = g.ref_free[iy * nx + ix0 - 1]
            px = g.ref[iy * nx + ix0 - 1, 0]
        else:
            inside = False
            px = g.origin[0] - 0.5 * cs
        for ix in range(ix0, ix1 + 1):
            c = iy * nx + ix
            qx = g.ref[c, 0]
            n = _crossings(g, c, px, y, qx, y, ix - 1)
            if ix > 0:
                n += _crossings(g, c - 1, px, y, qx, y, -1)
            if n % 2 == 1:
                inside = not inside
            g.ref_free[c] = inside
            px = qx


@njit(cache=True)
def insert_edges(g: EdgeGrid, ids: NDArray[np.int64], top: int) -> int:
    """List edges ``ids`` in their cells; a full cell block moves to the pool's end, twice as big.

    The edges are rows of :attr:`EdgeGrid.edges` with their :attr:`~EdgeGrid.edge_cells` set.

    Returns the pool's new used length, or -1 if the pool ran out (nothing is lost: the caller
    grows the pool and calls again; edges already listed are skipped).
    """
    nx = g.shape[0]
    for k in ids:
        lo_x, lo_y, hi_x, hi_y = (
            g.edge_cells[k, 0],
            g.edge_cells[k, 1],
            g.edge_cells[k, 2],
            g.edge_cells[k, 3],
        )
        for iy in range(lo_y, hi_y + 1):
            for ix in range(lo_x, hi_x + 1):
                c = iy * nx + ix
                s, n = g.cell_start[c], g.cell_len[c]
                listed = False
                for j in range(s, s + n):
                    if g.pool[j] == k:
                        listed = True
                        break
                if listed:
                    continue
                if n == g.cell_cap[c]:
                    cap = max(4, 2 * n)
                    if top + cap > g.pool.shape[0]:
                        return -1
                    g.pool[top : top + n] = g.pool[s : s + n]
                    g.cell_start[c] = top
                    g.cell_cap[c] = cap
                    s = top
                    top += cap
                g.pool[s + n] = k
                g.cell_len[c] = n + 1
    return top


@njit(cache=True)
def remove_edges(g: EdgeGrid, ids: NDArray[np.int64]) -> None:
    """Take edges ``ids`` out of every cell that lists them."""
    nx = g.shape[0]
    for k in ids:
        lo_x, lo_y, hi_x, hi_y = (
            g.edge_cells[k, 0],
            g.edge_cells[k, 1],
            g.edge_cells[k, 2],
            g.edge_cells[k, 3],
        )
        for iy in range(lo_y, hi_y + 1):
            for ix in range(lo_x, hi_x + 1):
                c = iy * nx + ix
                s, n = g.cell_start[c], g.cell_len[c]
                for j in range(s, s + n):
                    if g.pool[j] == k:
                        g.pool[j] = g.pool[s + n - 1]
                        g.pool[s + n - 1] = -1
                        g.cell_len[c] = n - 1
                        break


@njit(cache=True)
def scanline_free(
    edges: NDArray[np.float64], x0: float, y1: float, cell: float, size: int
) -> NDArray[np.bool_]:
    """Even-odd status of every cell centre of a ``size × size`` north-up grid, row by row.

    Row ``r`` is the line ``y = y1 − (r + ½)·cell``; the crossings of the boundary with it (same
    half-open rule as :func:`point_free`: an edge counts when exactly one end is above the line) are
    sorted once, so a whole row costs one pass.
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
