"""Pulling a path taut: greedy shortcuts, then a string pulled round the corners it leans on.

Both steps are checked exactly against the workspace's edge grid, and neither lengthens the path
(a shortcut obeys the triangle inequality; a vertex moves only towards its neighbours' chord).
:func:`~.smoothing.smooth` starts with them, and the neural samplers pull their seed path taut.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ..geometry.kernels import EdgeGrid, segment_free
from ..geometry.workspace import Workspace


def shortcut(ws: Workspace, path: ArrayLike) -> NDArray[np.float64]:
    """Greedy shortcutting: from each kept vertex jump to the farthest vertex it sees.

    Every vertex whose neighbours see each other is dropped, and more: the jump goes as far along
    the path as a free straight segment allows.
    """
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(p) <= 2:
        return p.copy()
    keep = [0]
    i = 0
    while i < len(p) - 1:
        rest = p[i + 1 :]
        free = ws.segments_free(np.repeat(p[i][None], len(rest), 0), rest)
        j = i + 1 + int(np.flatnonzero(free)[-1]) if free.any() else i + 1
        keep.append(j)
        i = j
    return p[keep]


TAUT_PASSES = 200
"""Most passes of :func:`tauten` (it stops earlier once a pass shortens the path by < 1e-6)."""

_LEAST_CUT_M = 0.1
"""Shortest cut of a corner by :func:`tauten` and least radius of a rounded corner, metres:
smaller ones would put waypoints millimetres apart (one after rounding to MISSION_ITEM_INT's
1e-7°) for a few millimetres of length."""

_PULL_STEPS = 12
"""Halvings of the move of one vertex towards its neighbours' chord (1/4096 of it at the end)."""


def tauten(ws: Workspace, path: ArrayLike, passes: int = TAUT_PASSES) -> NDArray[np.float64]:
    """Pull ``path`` (metres) taut in its homotopy class, as a string pulled at both ends.

    Each pass walks the interior vertices in order: a vertex whose neighbours see each other is
    dropped; any other moves towards its neighbours' chord (to the nearest point of it), as far as
    both its legs stay free (found by halving the move), and each leg is split at its midpoint so
    that the string can bend at the obstacle corner it leans on. Every leg stays free (each move
    is checked exactly), the length never grows (a move towards the chord shortens both legs'
    sum, a split keeps it), and the path converges to the locally shortest one around the same
    obstacles: the shortest path of its homotopy class, up to the planning margin.
    """
    p = np.ascontiguousarray(path, dtype=np.float64).reshape(-1, 2)
    if len(p) <= 2:
        return p.copy()
    return _tauten(ws.grid, p, passes)


@njit(cache=True)
def _tauten(g: EdgeGrid, p: NDArray[np.float64], passes: int) -> NDArray[np.float64]:
    """:func:`tauten` on ``(k, 2)`` points whose legs are free."""
    q = p.copy()
    length = _length(q)
    for _ in range(passes):
        q = _pull(g, q)
        q = _cut(g, q)
        new = _length(q)
        if new > length * (1.0 - 1e-6):
            break
        length = new
    return _pull(g, q)


@njit(cache=True)
def _length(q: NDArray[np.float64]) -> float:
    total = 0.0
    for i in range(q.shape[0] - 1):
        total += math.hypot(q[i + 1, 0] - q[i, 0], q[i + 1, 1] - q[i, 1])
    return total


@njit(cache=True)
def _pull(g: EdgeGrid, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """One pass: drop each vertex its neighbours bypass, else move it towards their chord."""
    out = np.empty_like(q)
    out[0, 0], out[0, 1] = q[0, 0], q[0, 1]  # by element: a row copy compiles a shape check
    m = 1
    for i in range(1, q.shape[0] - 1):
        ax, ay = out[m - 1, 0], out[m - 1, 1]
        bx, by = q[i + 1, 0], q[i + 1, 1]
        if segment_free(g, ax, ay, bx, by):
            continue
        vx, vy = q[i, 0], q[i, 1]
        dx, dy = bx - ax, by - ay
        dd = dx * dx + dy * dy
        t = 0.0 if dd == 0.0 else min(max(((vx - ax) * dx + (vy - ay) * dy) / dd, 0.0), 1.0)
        tx, ty = ax + t * dx - vx, ay + t * dy - vy
        # The whole move first, then halving between what is known free and what is not.
        lo, hi = 0.0, 1.0
        for step in range(_PULL_STEPS):
            f = 1.0 if step == 0 else 0.5 * (lo + hi)
            wx, wy = vx + f * tx, vy + f * ty
            if segment_free(g, ax, ay, wx, wy) and segment_free(g, wx, wy, bx, by):
                lo = f
                if step == 0:
                    break
            else:
                hi = f
        out[m, 0] = vx + lo * tx
        out[m, 1] = vy + lo * ty
        m += 1
    out[m, 0], out[m, 1] = q[-1, 0], q[-1, 1]
    return out[: m + 1].copy()


@njit(cache=True)
def _cut(g: EdgeGrid, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Each interior vertex's corner cut: it becomes two points on its legs, as far out as free.

    Both points are the same distance from the vertex (the largest, by halving, that keeps the
    cut and the shortened legs free, up to half the shorter leg); a corner that cannot be cut
    stays (as does one whose cut would be shorter than :data:`_LEAST_CUT_M`). Every leg of the
    result has been checked.
    """
    k = q.shape[0]
    out = np.empty((2 * k, 2))
    out[0, 0], out[0, 1] = q[0, 0], q[0, 1]  # by element: a row copy compiles a shape check
    m = 1
    for i in range(1, k - 1):
        ax, ay = out[m - 1, 0], out[m - 1, 1]
        vx, vy, bx, by = q[i, 0], q[i, 1], q[i + 1, 0], q[i + 1, 1]
        la, lb = math.hypot(ax - vx, ay - vy), math.hypot(bx - vx, by - vy)
        if la == 0.0 or lb == 0.0:
            continue
        ux, uy, wx, wy = (ax - vx) / la, (ay - vy) / la, (bx - vx) / lb, (by - vy) / lb
        lo, hi = 0.0, 0.5 * min(la, lb)
        for step in range(_PULL_STEPS):
            d = hi if step == 0 else 0.5 * (lo + hi)
            px, py, rx, ry = vx + d * ux, vy + d * uy, vx + d * wx, vy + d * wy
            # The cut and both shortened legs: in floating point a point "on" a leg that grazes
            # a corner can make a part of the leg touch it.
            if (
                segment_free(g, px, py, rx, ry)
                and segment_free(g, ax, ay, px, py)
                and segment_free(g, rx, ry, bx, by)
            ):
                lo = d
                if step == 0:
                    break
            else:
                hi = d
        if lo >= _LEAST_CUT_M:
            out[m, 0], out[m, 1] = vx + lo * ux, vy + lo * uy
            out[m + 1, 0], out[m + 1, 1] = vx + lo * wx, vy + lo * wy
            m += 2
        else:
            out[m, 0], out[m, 1] = q[i, 0], q[i, 1]
            m += 1
    out[m, 0], out[m, 1] = q[k - 1, 0], q[k - 1, 1]
    return out[: m + 1].copy()
