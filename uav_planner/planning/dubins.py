"""Dubins paths: the shortest curvature-bounded paths between two poses, and their free-space check.

A pose is ``(x, y, θ)``: metres east and north, heading in radians anticlockwise from east (the
local ENU frame's convention). A Dubins path joins two poses with at most three pieces, each a
left arc (L), a right arc (R) or a straight (S), arcs at the minimum turn radius ``r``; the
shortest is one of the six words LSL, RSR, LSR, RSL, RLR, LRL (Dubins 1957).

The words are solved in the normalised frame of Shkel & Lumelsky: the start at the origin facing
``α``, the goal at ``(d, 0)`` facing ``β`` (``d`` in units of ``r``). Each word gives three
piece lengths ``(t, p, q)`` (radians of arc, or units of ``r`` for the straight). Everything here
is JIT-compiled: the RRT* in :mod:`.dubins_rrt` calls it for every pair of poses it considers.

References
----------
L. E. Dubins, "On curves of minimal length with a constraint on average curvature", 1957.
A. M. Shkel, V. Lumelsky, "Classification of the Dubins set", Robotics and Autonomous Systems 2001.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..geometry.kernels import EdgeGrid, segment_free

WORDS = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")
"""The six Dubins words, in the order of their codes ``0 … 5``."""

_KINDS = np.array(
    [[1, 0, 1], [-1, 0, -1], [1, 0, -1], [-1, 0, 1], [-1, 1, -1], [1, -1, 1]], dtype=np.int64
)
"""Each word's pieces: +1 left arc, -1 right arc, 0 straight."""

SAGITTA_M = 0.02
"""Most distance between an arc and the chords it is checked by, metres: below the planning
margin (:data:`~uav_planner.geometry.workspace.PLANNING_MARGIN_M`, 5 cm), so a path whose chords
are in the planning free space has its arcs in the free space with the clearance."""

_TWO_PI = 2.0 * math.pi
_ROUND = 1e-10
"""Rounding a word's feasibility test forgives (a tangent of length 0 is a path, not none)."""


@njit(cache=True, inline="always")
def _mod2pi(a: float) -> float:
    """``a`` in ``[0, 2π)``; within rounding of 2π is 0 (a piece of −1e-16 rad is no full turn)."""
    m = a - _TWO_PI * math.floor(a / _TWO_PI)
    return 0.0 if m > _TWO_PI - 1e-9 else m


@njit(cache=True)
def _word(code: int, a: float, b: float, d: float) -> tuple[float, float, float]:
    """``(t, p, q)`` of word ``code`` in the normalised frame, or ``(-1, -1, -1)`` if it has none."""
    sa, ca = math.sin(a), math.cos(a)
    sb, cb = math.sin(b), math.cos(b)
    cab = math.cos(a - b)
    if code == 0:  # LSL
        p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
        if p2 < -_ROUND:
            return -1.0, -1.0, -1.0
        p2 = max(p2, 0.0)
        phi = math.atan2(cb - ca, d + sa - sb)
        return _mod2pi(phi - a), math.sqrt(p2), _mod2pi(b - phi)
    if code == 1:  # RSR
        p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
        if p2 < -_ROUND:
            return -1.0, -1.0, -1.0
        p2 = max(p2, 0.0)
        phi = math.atan2(ca - cb, d - sa + sb)
        return _mod2pi(a - phi), math.sqrt(p2), _mod2pi(phi - b)
    if code == 2:  # LSR
        p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
        if p2 < -_ROUND:
            return -1.0, -1.0, -1.0
        p2 = max(p2, 0.0)
        p = math.sqrt(p2)
        phi = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        return _mod2pi(phi - a), p, _mod2pi(phi - b)
    if code == 3:  # RSL
        p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb)
        if p2 < -_ROUND:
            return -1.0, -1.0, -1.0
        p2 = max(p2, 0.0)
        p = math.sqrt(p2)
        phi = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        return _mod2pi(a - phi), p, _mod2pi(b - phi)
    if code == 4:  # RLR
        c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
        if abs(c) > 1.0 + _ROUND:
            return -1.0, -1.0, -1.0
        c = min(max(c, -1.0), 1.0)
        phi = math.atan2(ca - cb, d - sa + sb)
        p = _mod2pi(_TWO_PI - math.acos(c))
        t = _mod2pi(a - phi + p / 2.0)
        return t, p, _mod2pi(a - b - t + p)
    # LRL
    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
    if abs(c) > 1.0 + _ROUND:
        return -1.0, -1.0, -1.0
    c = min(max(c, -1.0), 1.0)
    phi = math.atan2(ca - cb, d + sa - sb)
    p = _mod2pi(_TWO_PI - math.acos(c))
    t = _mod2pi(-a - phi + p / 2.0)
    return t, p, _mod2pi(b - a - t + p)


@njit(cache=True)
def _normalise(
    x0: float, y0: float, th0: float, x1: float, y1: float, th1: float, r: float
) -> tuple[float, float, float]:
    dx, dy = x1 - x0, y1 - y0
    theta = _mod2pi(math.atan2(dy, dx)) if dx != 0.0 or dy != 0.0 else 0.0
    return _mod2pi(th0 - theta), _mod2pi(th1 - theta), math.hypot(dx, dy) / r


@njit(cache=True)
def word_length(
    code: int, x0: float, y0: float, th0: float, x1: float, y1: float, th1: float, r: float
) -> float:
    """Length of one word from pose 0 to pose 1 at radius ``r``, metres (``inf``: no such path)."""
    a, b, d = _normalise(x0, y0, th0, x1, y1, th1, r)
    t, p, q = _word(code, a, b, d)
    if t < 0.0:
        return math.inf
    return (t + p + q) * r


@njit(cache=True)
def shortest(
    x0: float, y0: float, th0: float, x1: float, y1: float, th1: float, r: float
) -> tuple[int, float, float, float, float]:
    """The shortest Dubins path from pose 0 to pose 1 at turn radius ``r`` (metres).

    Returns ``(word code, t, p, q, length m)``: the pieces in the normalised units (radians of
    arc, straight in units of ``r``).
    """
    a, b, d = _normalise(x0, y0, th0, x1, y1, th1, r)
    best, bt, bp, bq, bw = math.inf, 0.0, 0.0, 0.0, -1
    for code in range(6):
        t, p, q = _word(code, a, b, d)
        if t >= 0.0 and t + p + q < best:
            best, bt, bp, bq, bw = t + p + q, t, p, q, code
    return bw, bt, bp, bq, best * r


@njit(cache=True)
def _advance(
    x: float, y: float, th: float, kind: int, s: float, r: float
) -> tuple[float, float, float]:
    """The pose after ``s`` (radians of arc, or units of ``r`` straight) of a piece of ``kind``."""
    if kind == 0:
        return x + s * r * math.cos(th), y + s * r * math.sin(th), th
    if kind == 1:
        return (
            x + r * (math.sin(th + s) - math.sin(th)),
            y - r * (math.cos(th + s) - math.cos(th)),
            th + s,
        )
    return (
        x - r * (math.sin(th - s) - math.sin(th)),
        y + r * (math.cos(th - s) - math.cos(th)),
        th - s,
    )


@njit(cache=True)
def _arc_step(r: float, sagitta: float) -> float:
    """Most radians of arc per chord so that the chord stays within ``sagitta`` of the arc."""
    c = 1.0 - sagitta / r
    return 2.0 * math.acos(c) if c > -1.0 else math.pi


@njit(cache=True)
def sample(
    x0: float,
    y0: float,
    th0: float,
    code: int,
    t: float,
    p: float,
    q: float,
    r: float,
    sagitta: float,
) -> NDArray[np.float64]:
    """``(k, 3)`` poses along a Dubins path: its piece ends, and arcs cut into chords.

    Each chord of an arc lies within ``sagitta`` metres of it; straights are one chord.
    """
    step = _arc_step(r, sagitta)
    lengths = (t, p, q)
    n = 1
    for i in range(3):
        if _KINDS[code, i] != 0:
            n += max(1, math.ceil(lengths[i] / step))
        else:
            n += 1
    out = np.empty((n, 3))
    out[0, 0], out[0, 1], out[0, 2] = x0, y0, th0
    x, y, th, k = x0, y0, th0, 1
    for i in range(3):
        kind = _KINDS[code, i]
        m = 1 if kind == 0 else max(1, math.ceil(lengths[i] / step))
        for _ in range(m):
            x, y, th = _advance(x, y, th, kind, lengths[i] / m, r)
            out[k, 0], out[k, 1], out[k, 2] = x, y, th
            k += 1
    return out


@njit(cache=True)
def path_free(
    g: EdgeGrid,
    x0: float,
    y0: float,
    th0: float,
    code: int,
    t: float,
    p: float,
    q: float,
    r: float,
    sagitta: float,
) -> bool:
    """Whether a Dubins path stays in the free space of ``g`` without touching its boundary.

    Exact for straights; each arc is checked by chords within ``sagitta`` of it, so the arc
    itself is free when the planning free space is ``sagitta`` tighter than the free space.
    """
    step = _arc_step(r, sagitta)
    lengths = (t, p, q)
    x, y, th = x0, y0, th0
    for i in range(3):
        kind = _KINDS[code, i]
        if lengths[i] <= 0.0:
            continue
        m = 1 if kind == 0 else max(1, math.ceil(lengths[i] / step))
        for _ in range(m):
            nx, ny, nth = _advance(x, y, th, kind, lengths[i] / m, r)
            if not segment_free(g, x, y, nx, ny):
                return False
            x, y, th = nx, ny, nth
    return True


def dubins_path(
    start: tuple[float, float, float], goal: tuple[float, float, float], radius_m: float
) -> tuple[str, float, NDArray[np.float64]]:
    """The shortest Dubins path between two poses, as its word, length and poses.

    Parameters
    ----------
    start, goal
        ``(x, y, θ)``: metres, metres, radians anticlockwise from east.
    radius_m
        Minimum turn radius, metres.

    Returns
    -------
    tuple
        ``(word, length m, (k, 3) poses)`` with arcs cut into chords within
        :data:`SAGITTA_M` of them.
    """
    if not (math.isfinite(radius_m) and radius_m > 0):
        raise ValueError(f"turn radius must be a finite number > 0 m, got {radius_m}")
    x0, y0, th0 = start
    x1, y1, th1 = goal
    code, t, p, q, length = shortest(x0, y0, th0, x1, y1, th1, radius_m)
    return WORDS[code], length, sample(x0, y0, th0, code, t, p, q, radius_m, SAGITTA_M)
