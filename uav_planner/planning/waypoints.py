"""Waypoints an autopilot flies as planned: short legs merged, corners fitted to the vehicle's cut.

An autopilot moves on to the next waypoint once it is within the acceptance radius of the current
one, and brakes or skips on legs shorter than that. So short legs are merged away where the merged
legs stay free (:func:`merge_short_legs`). And since the vehicle cuts each corner, and a taut
route touches the clearance at its corners, each waypoint is placed beyond its corner
(:func:`clear_cuts`): the vehicle turns at the corner itself, and its track is the taut route
rather than a cut into the clearance. :func:`flown_path` predicts the track a vehicle flies;
:func:`corner_stops` holds it at the waypoints where that track would still leave free space.

Every leg and track segment made is checked exactly with :meth:`Workspace.segments_free`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..geometry.workspace import Workspace
from .taut import _PULL_STEPS, _length


def merge_short_legs(ws: Workspace, path: ArrayLike, min_leg_m: float) -> NDArray[np.float64]:
    """Remove legs shorter than ``min_leg_m`` metres where the legs that replace them are free.

    A short leg loses its far end, else its near end (start and goal stay), else both ends give
    way to their midpoint, else to the corner where the legs on either side meet when extended;
    the first choice whose new legs pass :meth:`Workspace.segments_free` is taken (each of the
    first three is shorter than what it replaces; the corner, taken only within the short leg's
    length of it, adds a little: well under a millimetre where a taut path bends twice a few
    centimetres apart). A short leg none of them can remove stays (both its ends are needed to
    get round a zone); the vehicle may then pass its second waypoint at once, which
    :func:`flown_path` and :func:`corner_stops` account for.
    """
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    pts = list(p)
    i = 0
    while i < len(pts) - 1 and len(pts) > 2:
        if float(np.hypot(*(pts[i + 1] - pts[i]))) >= min_leg_m:
            i += 1
            continue
        for cut, keep in _merges(pts, i):
            chain = np.array(keep)
            if ws.segments_free(chain[:-1], chain[1:]).all():
                pts[cut] = keep[1:-1]
                i = max(cut.start - 1, 0)
                break
        else:
            i += 1
    return np.array(pts)


def flown_path(
    path: ArrayLike, acceptance_radius_m: float, stops: Sequence[int] = ()
) -> NDArray[np.float64]:
    """The track of a vehicle that turns for the next waypoint within the acceptance radius.

    It flies from where it is straight at the next waypoint and moves on once it comes within
    ``acceptance_radius_m`` metres of it (as PX4 and ArduPilot do, and as the simulated vehicle
    does); the points ``stops`` (indices into ``path``) and the last point are reached exactly
    (a waypoint with a hold time, the goal landed at or held).

    Returns
    -------
    numpy.ndarray
        ``(N, 2)`` metres: the start, the point where each interior waypoint counts as reached,
        the goal.
    """
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(p) <= 2 or acceptance_radius_m <= 0:
        return p.copy()
    track = [p[0]]
    for k, w in enumerate(p[1:-1], 1):
        d = w - track[-1]
        n = float(np.hypot(*d))
        if k in stops:
            track.append(w)
        else:
            track.append(
                track[-1] if n <= acceptance_radius_m else w - d * (acceptance_radius_m / n)
            )
    track.append(p[-1])
    return np.array(track)


def corner_stops(
    ws: Workspace, path: ArrayLike, acceptance_radius_m: float, held: Sequence[int] = ()
) -> tuple[int, ...]:
    """The waypoints a vehicle must fly to exactly so that its track stays free.

    Where the track :func:`flown_path` predicts leaves free space, the waypoint the blocked
    segment starts from becomes a stop (the vehicle then flies that leg as planned), until the
    track is free: at worst every waypoint stops and the track is the route itself. ``held``
    are waypoints flown to exactly already (a hold time of their own).

    Returns
    -------
    tuple of int
        Indices into ``path`` (interior waypoints only, ``held`` among them), ascending.
    """
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    stops: set[int] = set(held)
    r = acceptance_radius_m
    track = flown_path(p, r, tuple(stops))
    free = ws.segments_free(track[:-1], track[1:])
    start = 0
    while True:
        # The first blocked segment that starts at an interior waypoint not yet a stop (a
        # segment from a stop lies on its planned leg; the start is a stop of its own).
        k = next(
            (
                k
                for k in (start + np.flatnonzero(~free[start:])).tolist()
                if 1 <= k < len(p) - 1 and k not in stops
            ),
            None,
        )
        if k is None:
            return tuple(sorted(stops))
        stops.add(k)
        # The track changes from point k on, until it meets the one before (each point hangs
        # on the one before it only); the segments into and out of the changed points are
        # checked again, and the search goes on from the first of them.
        last = _retrack(p, track, r, stops, k)
        free[k - 1 : last + 1] = ws.segments_free(track[k - 1 : last + 1], track[k : last + 2])
        start = k - 1


_RETRACK_TOLERANCE_M = 1e-12
"""A recomputed track point this close to the one before it leaves the rest of the track as it
was (:func:`_retrack`), metres."""


def _retrack(
    p: NDArray[np.float64], track: NDArray[np.float64], r: float, stops: set[int], k: int
) -> int:
    """Recompute :func:`flown_path`'s ``track`` in place from point ``k`` with ``stops``.

    Returns the last index changed (the segments up to it and the one after it moved).
    """
    n = len(p)
    px, py = p[:, 0], p[:, 1]
    for j in range(k, n):
        if j == n - 1 or j in stops or r <= 0 or n <= 2:
            x, y = float(px[j]), float(py[j])
        else:
            bx, by = float(track[j - 1, 0]), float(track[j - 1, 1])
            dx, dy = float(px[j]) - bx, float(py[j]) - by
            dist = math.hypot(dx, dy)
            x, y = (bx, by) if dist <= r else (px[j] - dx * (r / dist), py[j] - dy * (r / dist))
        if j > k and math.hypot(x - track[j, 0], y - track[j, 1]) <= _RETRACK_TOLERANCE_M:
            return min(j - 1, n - 2)
        track[j] = (x, y)
    return n - 2


CUT_PUSH_STEPS = 6
"""Halvings of a corner's outward move in :func:`clear_cuts` (1/64 of the first clear one)."""

_CUT_PUSHES_M = (0.0, 0.05, 0.1, 0.2, 0.4, 0.8, 1.6, 3.2)
"""Outward moves of a track corner tried in turn by :func:`clear_cuts`, metres."""

_TOUCH_M = 1e-3
"""A leg of :func:`clear_cuts` may touch the planning free space's boundary this close to its
ends, metres: the exact planner's turns lie on it (the route checker's free space is the
:data:`~uav_planner.geometry.workspace.PLANNING_MARGIN_M` larger)."""


def clear_cuts(
    ws: Workspace,
    path: ArrayLike,
    acceptance_radius_m: float,
    *,
    max_length_m: float = math.inf,
) -> NDArray[np.float64]:
    """Waypoints whose corner cuts fly ``path`` (metres): the vehicle's track is the path.

    A vehicle turns for the next waypoint once within ``acceptance_radius_m`` (``R``) metres of
    the current one (:func:`flown_path`); a taut route touches the clearance at its corners, so
    flying its vertices as waypoints cuts into it. So each corner ``t`` becomes the point where
    the vehicle turns: its waypoint is ``t + R e``, with ``e`` the unit direction in which the
    vehicle arrives at ``t``; heading straight for it, the vehicle comes within ``R`` at ``t``
    and turns there for the next one. Where that waypoint's legs or the track are not free (an
    S-bend: the leg to the waypoint beyond the next corner cuts that corner), the corner (and
    the next one's first guess) moves outward along its bisector by the least distance that
    frees them (tried at :data:`_CUT_PUSHES_M`, then halved).

    A run of corners closer together than ``R`` (a taut path bends at several points round one
    grown zone corner) is one corner, where its outer legs meet; a sharp corner may become two
    (:func:`_split_sharp`). Corners are taken in order, each fitted to the track so far. One
    that no move frees (no room), or whose waypoint would come within ``R`` of a held one, is
    held: the route goes to the corner itself (moved out just enough to free its leg, else the
    run it stands for, whose legs may then be shorter than ``R``: both ends are needed in a
    passage too narrow for the cut), and :func:`corner_stops` then holds the vehicle there. If
    the route would be longer than ``max_length_m``, the corners whose fit costs most are held
    until it is not. A corner costs about ``2 R sin²(θ/2)`` metres for a turn of ``θ``.

    Every leg and track segment made is checked with :meth:`Workspace.segments_free` (but for
    :data:`_TOUCH_M` at a leg's ends); if a leg is not free, or the rounds run out, the input
    comes back unchanged.
    """
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    r = acceptance_radius_m
    if len(p) <= 2 or r <= 0:
        return p.copy()
    runs, corners = _corner_runs(p, r)
    corners, owner = _split_sharp(ws, np.vstack([p[:1], corners, p[-1:]]), r)
    given = {(tuple(a), tuple(b)) for a, b in itertools.pairwise(p)}
    held: set[int] = set()
    for _ in range(_CAP_ROUNDS):
        route, fitted = _fit_route(ws, p, [runs[i] for i in owner], corners, held, r)
        # Every leg made is free (a run put back keeps the input's legs, which may lie on the
        # boundary: the exact planner's round a zone's grown corner).
        if not all(
            (tuple(a), tuple(b)) in given or _leg_free(ws, a, b)
            for a, b in itertools.pairwise(route)
        ):
            break
        # A waypoint beyond its corner may come within r of a held corner next to it: hold it.
        legs = np.hypot(*np.diff(route, axis=0).T)
        crowded = {k for k, i in fitted.items() if min(legs[i - 1], legs[i]) < r}
        if crowded:
            held |= crowded
            continue
        excess = _length(route) - max_length_m
        if excess <= 0:
            return route
        # Hold the corners whose moves cost most, until they make up the excess.
        cost = {}
        for k, i in fitted.items():
            plain = route.copy()
            plain[i] = corners[k]
            cost[k] = _length(route) - _length(plain)
        for k in sorted(cost, key=cost.__getitem__, reverse=True):
            held.add(k)
            excess -= cost[k]
            if excess <= 0:
                break
    return p.copy()


_CAP_ROUNDS = 8
"""Most rounds of :func:`clear_cuts` that hold more corners (crowded ones, or for the length cap)."""


def _fit_route(
    ws: Workspace,
    p: NDArray[np.float64],
    runs: list[list[int]],
    corners: NDArray[np.float64],
    held: set[int],
    r: float,
) -> tuple[NDArray[np.float64], dict[int, int]]:
    """:func:`clear_cuts`'s route with the corners ``held`` held; and where each fitted one is.

    ``corners`` holds the start, each run's corner, the goal. Returns the route and, for each
    corner fitted, its index in the route.
    """
    n = len(corners)
    out: list[NDArray[np.float64]] = [p[:1]]
    fitted: dict[int, int] = {}
    track, way, stop, count = p[0], p[0], False, 1
    for k in range(1, n - 1):
        fit = None
        if k not in held:
            fit = _fit_corner(ws, track, way, corners[k - 1 : k + 3], k + 1 == n - 1, stop, r)
        if fit is not None:
            way, track = fit
            out.append(way[None])
            fitted[k] = count
            count, stop = count + 1, False
            continue
        # Held: the vehicle flies to the corner itself (or the run it stands for) and turns.
        # A corner on the boundary (the exact planner's) moves out as little as frees its leg.
        out_k = _outward(corners[k - 1 : k + 2])
        free = next((d for d in _CUT_PUSHES_M if _leg_free(ws, way, corners[k] + d * out_k)), None)
        if free is not None:
            kept = (corners[k] + free * out_k)[None]
        elif k > 1 and runs[k - 2] is runs[k - 1] and k - 1 not in fitted:
            continue  # the other half of a split corner put the run back already
        else:
            kept = p[runs[k - 1]]
        out.append(kept)
        count += len(kept)
        track = way = kept[-1]
        stop = True
    out.append(p[-1:])
    return np.vstack(out), fitted


def _split_sharp(
    ws: Workspace, corners: NDArray[np.float64], r: float
) -> tuple[NDArray[np.float64], list[int]]:
    """``corners`` with each sharp one cut in two where that makes the route shorter.

    A corner becomes the two ends of the longest free cut of it (as :func:`~.taut.tauten` cuts),
    when their waypoints (each ``r`` metres beyond it, as :func:`clear_cuts` places them) are at
    least ``r`` apart and the route through them is shorter than through the corner's one
    waypoint: two half turns cost less than one whole (about ``2 r sin²(θ / 2)`` each for a turn
    ``θ``). Returns the corners (start and goal included) and, for each interior one, the index
    of the corner of ``corners`` it comes from (less one: the index of its run).
    """
    out, owner = [corners[0]], []
    for k in range(1, len(corners) - 1):
        a, v, b = corners[k - 1], corners[k], corners[k + 1]
        cut = _bevel(ws, a, v, b)
        if cut is not None:
            t1, t2 = cut
            w1, w2 = t1 + r * _unit(v - a), t2 + r * _unit(t2 - t1)
            one = _length(np.array([a, v + r * _unit(v - a), b]))
            if (
                np.hypot(*(w2 - w1)) >= _SPLIT_SPACING * r
                and _length(np.array([a, w1, w2, b])) < one
            ):
                out.extend([t1, t2])
                owner.extend([k - 1, k - 1])
                continue
        out.append(v)
        owner.append(k - 1)
    out.append(corners[-1])
    return np.array(out), owner


def _bevel(
    ws: Workspace, a: NDArray[np.float64], v: NDArray[np.float64], b: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """The ends of the longest free cut of corner ``v`` (the same distance along both legs).

    Up to half of the shorter leg; found by halving, then refined (``None``: none is free).
    """
    u1, u2 = _unit(a - v), _unit(b - v)
    hi = 0.5 * min(float(np.hypot(*(a - v))), float(np.hypot(*(b - v))))

    def free(d: float) -> bool:
        return bool(ws.segments_free((v + d * u1)[None], (v + d * u2)[None])[0])

    lo = hi
    for _ in range(_PULL_STEPS):
        if free(lo):
            break
        hi, lo = lo, lo / 2
    else:
        return None
    for _ in range(_PULL_STEPS if hi > lo else 0):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if free(mid) else (lo, mid)
    return v + lo * u1, v + lo * u2


_SPLIT_SPACING = 1.2
"""Least spacing of a split corner's two waypoints in :func:`_split_sharp`, over the acceptance
radius: the room for their outward moves (a move may bring them closer)."""


def _corner_runs(p: NDArray[np.float64], r: float) -> tuple[list[list[int]], NDArray[np.float64]]:
    """The interior vertices of ``p`` in runs joined by legs shorter than ``r`` metres.

    Returns the runs and each one's corner: its vertex, or where its outer legs meet (a run
    whose outer legs do not meet near it is split into its vertices).
    """
    runs: list[list[int]] = []
    for i in range(1, len(p) - 1):
        if runs and runs[-1][-1] == i - 1 and float(np.hypot(*(p[i] - p[i - 1]))) < r:
            runs[-1].append(i)
        else:
            runs.append([i])
    out: list[list[int]] = []
    corners: list[NDArray[np.float64]] = []
    for run in runs:
        meet = None if len(run) == 1 else _legs_meet(*p[[run[0] - 1, run[0], run[-1], run[-1] + 1]])
        if meet is not None:
            out.append(run)
            corners.append(meet)
        else:
            out.extend([i] for i in run)
            corners.extend(p[run])
    return out, np.array(corners).reshape(-1, 2)


def _unit(d: NDArray[np.float64]) -> NDArray[np.float64]:
    n = float(np.hypot(*d))
    return d / n if n > 0 else np.zeros(2)


def _fit_corner(
    ws: Workspace,
    track: NDArray[np.float64],
    way: NDArray[np.float64],
    corners: NDArray[np.float64],
    goal: bool,
    held: bool,
    r: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """The waypoint of a corner and where the vehicle turns there, or ``None`` (no room).

    ``track`` is where the vehicle turned for it, ``way`` the waypoint before it, ``corners``
    the corner before it, it, and the one or two after it; ``goal``: the one after it is the
    goal (reached exactly); ``held``: the vehicle is held at ``track`` (a corner left as it was). The next corner may move outward too (where its own fit will take
    it), as an S-bend needs: the leg to its waypoint would else cut it.
    """
    corner = corners[1]

    def fit(d: float) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        t = corner + d * _outward(corners[:3])
        w = t + r * _unit(t - track)
        if np.hypot(*(w - way)) < r or np.hypot(*(w - track)) <= r:
            return None
        if not _leg_free(ws, way, w):
            return None
        for e in (0.0,) if goal else _CUT_PUSHES_M:
            nxt = corners[2] + e * _outward(corners[1:4]) if not goal else corners[2]
            after = nxt if goal else nxt + r * _unit(nxt - t)
            # From a held corner the track is its leg, which may touch (see _TOUCH_M).
            into = _leg_free(ws, track, t) if held else ws.segments_free(track[None], t[None])[0]
            if into and _leg_free(ws, w, after) and ws.segments_free(t[None], nxt[None])[0]:
                return w, t
        return None

    tried = 0.0
    for d in _CUT_PUSHES_M:
        found = fit(d)
        if found is not None:
            break
        tried = d
    else:
        return None
    lo, hi = tried, d
    for _ in range(CUT_PUSH_STEPS if d > 0 else 0):
        mid = 0.5 * (lo + hi)
        better = fit(mid)
        if better is not None:
            hi, found = mid, better
        else:
            lo = mid
    return found


def _outward(abc: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit vector from corner ``abc[1]`` away from the inside of its turn (0: it does not turn)."""
    u = -(_unit(abc[0] - abc[1]) + _unit(abc[2] - abc[1]))
    return _unit(u) if float(np.hypot(*u)) > 1e-9 else np.zeros(2)


def _leg_free(ws: Workspace, a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
    """Whether leg ``a → b`` is free, or free but for :data:`_TOUCH_M` at each end (see there)."""
    if ws.segments_free(a[None], b[None])[0]:
        return True
    n = float(np.hypot(*(b - a)))
    end = b - (b - a) * (_TOUCH_M / n) if n > _TOUCH_M else a
    start = a + (b - a) * (_TOUCH_M / n) if n > 2 * _TOUCH_M else a
    return bool(ws.segments_free(start[None], end[None])[0])


def _merges(
    pts: list[NDArray[np.float64]], i: int
) -> list[tuple[slice, list[NDArray[np.float64]]]]:
    """Ways to remove the short leg ``pts[i] → pts[i + 1]``: (points replaced, the new chain).

    Each new chain runs from the point before the replaced ones to the point after them.
    """
    last = len(pts) - 1
    out: list[tuple[slice, list[NDArray[np.float64]]]] = []
    if i + 1 < last:  # drop the far end
        out.append((slice(i + 1, i + 2), [pts[i], pts[i + 2]]))
    if i > 0:  # drop the near end
        out.append((slice(i, i + 1), [pts[i - 1], pts[i + 1]]))
    if i > 0 and i + 1 < last:  # both ends meet halfway
        mid = (pts[i] + pts[i + 1]) / 2
        out.append((slice(i, i + 2), [pts[i - 1], mid, pts[i + 2]]))
        # Both ends give way to the corner where the legs on either side meet when extended: a
        # taut path bends twice, a few cm apart, round one grown corner; this is that corner.
        corner = _legs_meet(pts[i - 1], pts[i], pts[i + 1], pts[i + 2])
        if corner is not None:
            out.append((slice(i, i + 2), [pts[i - 1], corner, pts[i + 2]]))
    return out


def _legs_meet(
    a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64], d: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    """Where the leg ``a → b`` extended past ``b`` meets the leg ``d → c`` extended past ``c``.

    ``None`` when the legs are parallel, meet behind ``b`` or ``c``, or meet farther from the
    middle of ``b → c`` than its length.
    """
    u, v = b - a, c - d
    det = u[0] * -v[1] + v[0] * u[1]  # of the system b + s·u = c + t·v
    if abs(det) < 1e-12:
        return None
    w = c - b
    s = (w[0] * -v[1] + v[0] * w[1]) / det
    t = (u[0] * w[1] - u[1] * w[0]) / det
    if s < 0 or t < 0:
        return None
    corner = b + s * u
    # Near the short leg only (nearly parallel legs meet far off).
    return corner if np.hypot(*(corner - (b + c) / 2)) <= np.hypot(*w) else None
