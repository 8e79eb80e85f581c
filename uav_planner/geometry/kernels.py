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
    cells
        ``(nx*ny, 3)`` per cell (index ``iy*nx + ix``): where its block of :attr:`pool` starts,
        how many edge indices it holds and how many it has room for (one row: a query reads its
        start and length from one cache line).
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
    cells: NDArray[np.int64]
    pool: NDArray[np.int64]
    ref: NDArray[np.float64]
    ref_free: NDArray[np.bool_]


@njit(cache=True, inline="always")
def _dist(ax: float, ay: float, bx: float, by: float) -> float:
    return math.sqrt((ax - bx) ** 2 + (ay - by) ** 2)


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
def _crossings(g: EdgeGrid, c: int, ax: float, ay: float, bx: float, by: float) -> int:
    """Boundary edges of cell ``c`` that the segment A→B crosses.

    An edge counts when its ends lie on strictly different sides of the line AB (an end on the
    line counts as below: the half-open rule of a ray cast) and A and B lie on different sides of
    the edge's line.
    """
    n = 0
    for j in range(g.cells[c, 0], g.cells[c, 0] + g.cells[c, 1]):
        k = g.pool[j]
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
def point_free(g: EdgeGrid, x: float, y: float) -> bool:
    """Whether (x, y) lies in the free space.

    The cell's reference point has a known status; each boundary edge that the segment from it
    to (x, y) crosses flips the status (half-open rule at vertices, as for a ray).
    """
    c = _cell_of(g, x, y)
    if c < 0:
        return False
    crossed = _crossings(g, c, g.ref[c, 0], g.ref[c, 1], x, y)
    return g.ref_free[c] != (crossed % 2 == 1)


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
        for j in range(g.cells[c, 0], g.cells[c, 0] + g.cells[c, 1]):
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
    pad = _pad(cell, shape)
    lo = np.stack([np.minimum(e[:, 0], e[:, 2]), np.minimum(e[:, 1], e[:, 3])], 1) - pad
    hi = np.stack([np.maximum(e[:, 0], e[:, 2]), np.maximum(e[:, 1], e[:, 3])], 1) + pad
    lo_c = np.clip(np.floor((lo - origin) / cell), 0, shape - 1).astype(np.int64)
    hi_c = np.clip(np.floor((hi - origin) / cell), 0, shape - 1).astype(np.int64)
    return np.ascontiguousarray(np.hstack([lo_c, hi_c]))


@njit(cache=True)
def _pad(cell: float, shape: NDArray[np.int64]) -> float:
    """How far, metres, an edge is widened when it is listed in cells (a hair of the grid's side)."""
    return 1e-9 * max(max(shape[0], shape[1]) * cell, 1.0)


@njit(cache=True)
def _row_columns(g: EdgeGrid, k: int, iy: int) -> tuple[int, int]:
    """The columns of row ``iy`` that edge ``k`` meets, widened by the pad (empty: lo > hi).

    The edge is clipped to the row's band of y (widened by the pad); the columns are those its
    x-extent there covers. So an edge is listed only in the cells it crosses, not in every cell of
    its bounding box (a long diagonal edge meets O(n) cells of an n × n grid, not O(n²)).
    """
    cs = g.cell[0]
    pad = _pad(cs, g.shape)
    x1, y1, x2, y2 = g.edges[k, 0], g.edges[k, 1], g.edges[k, 2], g.edges[k, 3]
    yb0 = g.origin[1] + iy * cs - pad
    yb1 = g.origin[1] + (iy + 1) * cs + pad
    if y1 == y2:
        xa, xb = min(x1, x2), max(x1, x2)
    else:
        t0 = (yb0 - y1) / (y2 - y1)
        t1 = (yb1 - y1) / (y2 - y1)
        lo_t, hi_t = max(min(t0, t1), 0.0), min(max(t0, t1), 1.0)
        if lo_t > hi_t:
            return 1, 0
        xa = x1 + lo_t * (x2 - x1)
        xb = x1 + hi_t * (x2 - x1)
        xa, xb = min(xa, xb), max(xa, xb)
    lo = math.floor((xa - pad - g.origin[0]) / cs)
    hi = math.floor((xb + pad - g.origin[0]) / cs)
    return max(lo, g.edge_cells[k, 0]), min(hi, g.edge_cells[k, 2])


@njit(cache=True)
def _pairs(g: EdgeGrid, n: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Every (edge, cell) listing of the first ``n`` edges, in edge order.

    One kernel that counts, then fills: each kernel called from Python costs its own
    compilation on a first run (0.3-0.8 s), and these two shared everything.
    """
    total = 0
    for k in range(n):
        for iy in range(g.edge_cells[k, 1], g.edge_cells[k, 3] + 1):
            lo, hi = _row_columns(g, k, iy)
            if hi >= lo:
                total += hi - lo + 1
    edge = np.empty(total, dtype=np.int64)
    cell = np.empty(total, dtype=np.int64)
    m = 0
    nx = g.shape[0]
    for k in range(n):
        for iy in range(g.edge_cells[k, 1], g.edge_cells[k, 3] + 1):
            lo, hi = _row_columns(g, k, iy)
            for ix in range(lo, hi + 1):
                edge[m] = k
                cell[m] = iy * nx + ix
                m += 1
    return edge, cell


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
    rows, cols = np.divmod(np.arange(nx * ny), nx)
    grid = EdgeGrid(
        edges=edges,
        edge_cells=edge_cell_ranges(edges, origin, cell, shape),
        origin=origin,
        cell=np.array([cell]),
        shape=shape,
        cells=np.zeros((nx * ny, 3), dtype=np.int64),
        pool=np.zeros(0, dtype=np.int64),
        ref=np.stack([ox + (cols + 0.5) * cell, oy + (rows + 0.5) * cell], axis=1),
        ref_free=np.zeros(nx * ny, dtype=np.bool_),
    )
    # Every (edge, cell) listing, sorted by cell: a CSR layout, then room to spare in each block.
    k, cells = _pairs(grid, len(edges))
    order = np.argsort(cells, kind="stable")
    counts = np.bincount(cells, minlength=nx * ny).astype(np.int64)
    cap = counts + np.maximum(4, counts // 2)
    start = np.concatenate([[0], np.cumsum(cap)[:-1]]).astype(np.int64)
    pool = np.full(int(cap.sum()) * 2, -1, dtype=np.int64)
    rank = np.arange(len(k)) - np.repeat(np.cumsum(counts) - counts, counts)
    pool[start[cells[order]] + rank] = k[order]
    grid = grid._replace(cells=np.ascontiguousarray(np.stack([start, counts, cap], 1)), pool=pool)
    update_ref_status(grid, 0, 0, nx - 1, ny - 1)
    return grid


@njit(cache=True)
def update_ref_status(g: EdgeGrid, ix0: int, iy0: int, ix1: int, iy1: int) -> None:
    """Recompute the reference status of cells ``ix0..ix1`` × ``iy0..iy1`` (inclusive).

    Along each row, the status is carried from the cell left of the range (or from a point left
    of the grid, which is outside) to each reference point in turn, flipped by every boundary
    edge crossed on the way. The step between two neighbouring centres is split where it leaves
    the first cell: each half lies in one cell and is tested against that cell's edges. An edge
    through the split point counts in exactly one half (the half-open rule of
    :func:`point_free`, which decides by the side the far end lies on).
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
            mx = g.origin[0] + ix * cs  # the boundary between cells ix - 1 and ix
            n = _crossings(g, c, mx, y, qx, y)
            if ix > 0:
                n += _crossings(g, c - 1, px, y, mx, y)
            else:
                n += _crossings(g, c, px, y, mx, y)  # left of the grid: no edges but cell 0's
            if n % 2 == 1:
                inside = not inside
            g.ref_free[c] = inside
            px = qx


@njit(cache=True)
def insert_edges(g: EdgeGrid, ids: NDArray[np.int64], top: int) -> int:
    """List edges ``ids`` in the cells they cross; a full cell block moves to the pool's end.

    The rows of :attr:`EdgeGrid.edges` and :attr:`~EdgeGrid.edge_cells` of ``ids`` must be set.
    A block that is full moves to the pool's end with twice the room. Returns the pool's new used
    length, or -1 if the pool ran out (nothing is lost: the caller grows the pool and calls
    again; edges already listed are skipped).
    """
    nx = g.shape[0]
    for k in ids:
        for iy in range(g.edge_cells[k, 1], g.edge_cells[k, 3] + 1):
            lo, hi = _row_columns(g, k, iy)
            for ix in range(lo, hi + 1):
                c = iy * nx + ix
                s, n = g.cells[c, 0], g.cells[c, 1]
                listed = False
                for j in range(s, s + n):
                    if g.pool[j] == k:
                        listed = True
                        break
                if listed:
                    continue
                if n == g.cells[c, 2]:
                    cap = max(4, 2 * n)
                    if top + cap > g.pool.shape[0]:
                        return -1
                    for j in range(n):  # by element: a slice copy compiles a shape check
                        g.pool[top + j] = g.pool[s + j]
                    g.cells[c, 0] = top
                    g.cells[c, 2] = cap
                    s = top
                    top += cap
                g.pool[s + n] = k
                g.cells[c, 1] = n + 1
    return top


@njit(cache=True)
def remove_edges(g: EdgeGrid, ids: NDArray[np.int64]) -> None:
    """Take edges ``ids`` out of every cell that lists them (their rows must be unchanged)."""
    nx = g.shape[0]
    for k in ids:
        for iy in range(g.edge_cells[k, 1], g.edge_cells[k, 3] + 1):
            lo, hi = _row_columns(g, k, iy)
            for ix in range(lo, hi + 1):
                c = iy * nx + ix
                s, n = g.cells[c, 0], g.cells[c, 1]
                for j in range(s, s + n):
                    if g.pool[j] == k:
                        g.pool[j] = g.pool[s + n - 1]
                        g.pool[s + n - 1] = -1
                        g.cells[c, 1] = n - 1
                        break


@njit(cache=True)
def scanline_free(
    edges: NDArray[np.float64], x0: float, y1: float, cell: float, size: int
) -> NDArray[np.bool_]:
    """Even-odd status of every cell centre of a ``size × size`` north-up grid, row by row.

    Row ``r`` is the line ``y = y1 − (r + ½)·cell``; a centre is inside when an odd number of the
    boundary's crossings with it (same half-open rule as :func:`point_free`: an edge counts when
    exactly one end is above the line) lie strictly east of it. Each crossing is tallied at the
    last centre west of it, and a row's tallies summed from the east: one pass per row, without
    sorting: numba's ``np.sort`` alone took 3.3 s to compile on a busy machine, a written-out
    heapsort 0.5 s, and this needs neither.
    """
    out = np.zeros((size, size), dtype=np.bool_)
    last = np.zeros(size, dtype=np.int64)  # crossings whose last centre west of them is c
    for r in range(size):
        y = y1 - (r + 0.5) * cell
        last[:] = 0
        for k in range(edges.shape[0]):
            ax, ay, bx, by = edges[k, 0], edges[k, 1], edges[k, 2], edges[k, 3]
            if (ay > y) != (by > y):
                xs = ax + (y - ay) * (bx - ax) / (by - ay)
                # The last c with x0 + (c + ½)·cell < xs: estimated, then settled on the very
                # comparison the centres make.
                c = int(min(max(math.floor((xs - x0) / cell - 0.5), -1.0), size - 1.0))
                while c + 1 < size and x0 + (c + 1.5) * cell < xs:
                    c += 1
                while c >= 0 and not x0 + (c + 0.5) * cell < xs:
                    c -= 1
                if c >= 0:
                    last[c] += 1
        east = 0
        for c in range(size - 1, -1, -1):
            east += last[c]
            out[r, c] = east % 2 == 1
    return out
