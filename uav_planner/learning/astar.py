"""8-connected A* on an occupancy grid: the optimal grid path that labels the U-Net's training maps.

Moves go to the 8 neighbours, costing 1 cell straight and √2 cells diagonally. A diagonal move is
allowed only when both cells it passes between are free (no corner cutting), so consecutive path
cells never touch an obstacle cell only at a corner. The heuristic is the octile distance, which is
consistent for these costs, so the first time the goal is popped its cost is optimal.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

SQRT2 = math.sqrt(2.0)

_DR = np.array([-1, 1, 0, 0, -1, -1, 1, 1], dtype=np.int64)
_DC = np.array([0, 0, -1, 1, -1, 1, -1, 1], dtype=np.int64)


@njit(cache=True)
def _octile(r: int, c: int, gr: int, gc: int) -> float:
    dr, dc = abs(r - gr), abs(c - gc)
    lo, hi = min(dr, dc), max(dr, dc)
    return (hi - lo) + SQRT2 * lo


@njit(cache=True)
def _astar(
    blocked: NDArray[np.bool_],
    sr: int,
    sc: int,
    gr: int,
    gc: int,
    dr: NDArray[np.int64],
    dc: NDArray[np.int64],
) -> NDArray[np.int64]:
    h, w = blocked.shape
    n = h * w
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    start, goal = sr * w + sc, gr * w + gc
    g[start] = 0.0
    heap = [(_octile(sr, sc, gr, gc), start)]
    while heap:
        _, u = heapq.heappop(heap)
        if closed[u]:
            continue
        closed[u] = True
        if u == goal:
            break
        r, c = u // w, u % w
        for k in range(8):
            nr, nc = r + dr[k], c + dc[k]
            if nr < 0 or nr >= h or nc < 0 or nc >= w or blocked[nr, nc]:
                continue
            diagonal = k >= 4
            if diagonal and (blocked[nr, c] or blocked[r, nc]):
                continue
            v = nr * w + nc
            if closed[v]:
                continue
            cost = g[u] + (SQRT2 if diagonal else 1.0)
            if cost < g[v]:
                g[v] = cost
                parent[v] = u
                heapq.heappush(heap, (cost + _octile(nr, nc, gr, gc), v))
    if not closed[goal]:
        return np.zeros((0, 2), dtype=np.int64)
    count = 1
    v = goal
    while v != start:
        v = parent[v]
        count += 1
    out = np.empty((count, 2), dtype=np.int64)
    v = goal
    for i in range(count - 1, -1, -1):
        out[i, 0], out[i, 1] = v // w, v % w
        if i > 0:
            v = parent[v]
    return out


def disc_offsets(radius: float) -> NDArray[np.int64]:
    """``(K, 2)`` integer ``(drow, dcol)`` offsets within ``radius`` cells of the origin."""
    k = math.floor(radius)
    dr, dc = np.mgrid[-k : k + 1, -k : k + 1]
    keep = dr**2 + dc**2 <= radius**2
    return np.stack([dr[keep], dc[keep]], -1).astype(np.int64)


def dilate(mask: NDArray[np.bool_], radius: float) -> NDArray[np.bool_]:
    """``mask`` grown by a disc of ``radius`` cells (cells whose centre is within ``radius`` of a
    True cell's centre); cells beyond the edge count as False."""
    if radius <= 0:
        return mask.copy()
    k = math.floor(radius)
    h, w = mask.shape
    padded = np.zeros((h + 2 * k, w + 2 * k), dtype=np.bool_)
    for dr, dc in disc_offsets(radius):
        padded[k + dr : k + dr + h, k + dc : k + dc + w] |= mask
    return padded[k : k + h, k : k + w]


def astar(
    blocked: NDArray[np.bool_],
    start: tuple[int, int],
    goal: tuple[int, int],
    *,
    clearance_px: float = 0.0,
) -> NDArray[np.int64] | None:
    """The optimal 8-connected path from ``start`` to ``goal`` cells.

    Parameters
    ----------
    blocked
        ``(H, W)`` True for obstacle cells.
    start, goal
        ``(row, col)`` cells.
    clearance_px
        The search keeps this many cells away from every obstacle cell (obstacles grown by a disc
        of this radius); ``0`` plans on ``blocked`` as given.

    Returns
    -------
    numpy.ndarray or None
        ``(N, 2)`` ``(row, col)`` cells from start to goal inclusive, or ``None`` when the goal is
        unreachable or an end cell is blocked.
    """
    grid = dilate(blocked, clearance_px) if clearance_px > 0 else blocked
    grid = np.ascontiguousarray(grid, dtype=np.bool_)
    (sr, sc), (gr, gc) = start, goal
    h, w = grid.shape
    for r, c in (start, goal):
        if not (0 <= r < h and 0 <= c < w) or grid[r, c]:
            return None
    path = _astar(grid, int(sr), int(sc), int(gr), int(gc), _DR, _DC)
    return path if len(path) else None


def path_length(path: NDArray[np.int64]) -> float:
    """Length of a cell path in cells: 1 per straight step, √2 per diagonal step."""
    steps = np.abs(np.diff(path, axis=0)).sum(axis=1)
    return float(np.sum(np.where(steps == 2, SQRT2, 1.0)))
