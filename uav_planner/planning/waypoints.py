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
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeAlias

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
    deadline: float | None = None,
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
    passage too narrow for the cut), and :func:`corner_stops` then holds the vehicle there; a
    held corner whose leg from the held one before cuts its bend puts back that one's run too.

    A corner costs about ``2 R sin²(θ/2)`` metres for a turn of ``θ``. If the route would be
    longer than ``max_length_m``, the corners whose fit costs most are first flown in parts
    where that is shorter (:func:`_fans`: turns at points before and after the corner, or two
    close corners merged), and then held one at a time until it is not: of the few costliest,
    the one whose hold shortens the route most for each waypoint it holds. Once ``deadline`` (a
    :func:`time.perf_counter` value, seconds; ``None``: none) has passed, the costliest corner
    is held at once instead.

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
    spare: dict[int, _Fan] | None = None  # found once the route is over the cap
    fans: dict[int, _Fan] = {}
    given = {(tuple(a), tuple(b)) for a, b in itertools.pairwise(p)}
    held: set[int] = set()
    runs = [runs[i] for i in owner]
    rounds = _CAP_ROUNDS + len(corners)
    while rounds > 0:
        rounds -= 1
        route, fitted = _fit_fanned(ws, p, runs, corners, held, fans, r)
        # A fan that does not fit whole, or crowds a neighbour, gives way to its corner alone.
        legs = np.hypot(*np.diff(route, axis=0).T)
        crowded = {k for k, at in fitted.items() if min(legs[at[0] - 1], legs[at[-1]]) < r}
        broken = {
            k
            for k, fan in fans.items()
            if len(fitted.get(k, ())) < 1 + len(fan.before) + len(fan.after)
        } | (crowded & fans.keys())
        if broken:
            for k in broken:
                del fans[k]
            continue
        # Every leg made is free (a run put back keeps the input's legs, which may lie on the
        # boundary: the exact planner's round a zone's grown corner).
        if not all(
            (tuple(a), tuple(b)) in given or _leg_free(ws, a, b)
            for a, b in itertools.pairwise(route)
        ):
            break
        # A waypoint beyond its corner may come within r of a held corner next to it: hold it.
        if crowded:
            held |= crowded
            continue
        excess = _length(route) - max_length_m
        if excess <= 0:
            return route
        cost = {}
        for k, at in fitted.items():
            plain = np.delete(route, at[1:], axis=0)
            plain[at[0]] = corners[k]
            cost[k] = _length(route) - _length(plain)
        order = sorted(cost, key=cost.__getitem__, reverse=True)
        # Fan the corners whose moves cost most, where a fan is shorter, until they make up the
        # excess; then hold them.
        late = deadline is not None and time.perf_counter() >= deadline
        if spare is None:
            spare = {} if late else _fans(ws, corners, r)
            rounds += 2 * len(spare)
        if not late and any(k in spare for k in order):
            _take_fans([k for k in order if k in spare], spare, fans, held, excess)
            continue
        if not order:
            break
        best = (
            order[0]
            if late
            else _best_hold(ws, p, runs, corners, held, fans, r, order, (route, fitted))
        )
        held.add(best)
        fans.pop(best, None)
    return p.copy()


_Placed: TypeAlias = dict[int, list[int]]
"""Where the waypoints of each corner fitted lie in a :func:`clear_cuts` route, by corner."""


def _fit_fanned(
    ws: Workspace,
    p: NDArray[np.float64],
    runs: list[list[int]],
    corners: NDArray[np.float64],
    held: set[int],
    fans: dict[int, _Fan],
    r: float,
) -> tuple[NDArray[np.float64], _Placed]:
    """:func:`_fit_route` with ``fans`` flown in their parts; ``runs`` is each corner's run.

    Returns the route and, for each corner fitted, where its waypoints are in it.
    """
    flat, base = _fanned(corners, fans)
    route, placed = _fit_route(
        ws,
        p,
        [runs[base[j] - 1] for j in range(1, len(flat) - 1)],
        flat,
        {j for j in range(1, len(flat) - 1) if base[j] in held},
        r,
    )
    fitted: _Placed = {}
    for j, i in placed.items():
        fitted.setdefault(base[j], []).append(i)
    return route, fitted


def _take_fans(
    order: list[int], spare: dict[int, _Fan], fans: dict[int, _Fan], held: set[int], excess: float
) -> None:
    """Move the fans of ``order`` from ``spare`` to ``fans`` until they gain ``excess`` metres.

    A fan that would stand for a corner held or fanned already is dropped.
    """
    for k in order:
        fan = spare.pop(k)
        taken = {j + i for j, f in fans.items() for i in f.span} | held
        if taken.isdisjoint(k + i for i in fan.span):
            fans[k] = fan
            excess -= fan.gain
        if excess <= 0:
            return


def _best_hold(
    ws: Workspace,
    p: NDArray[np.float64],
    runs: list[list[int]],
    corners: NDArray[np.float64],
    held: set[int],
    fans: dict[int, _Fan],
    r: float,
    order: list[int],
    now: tuple[NDArray[np.float64], _Placed],
) -> int:
    """The corner to hold next, of the first :data:`_HOLD_TRIALS` of ``order`` (costliest first).

    The one whose hold shortens the route ``now`` most for each waypoint it holds (a corner held
    may put back its run, or make a neighbour's fit dearer); the first where none shortens it.
    """
    length, held_now = _length(now[0]), _held_points(*now)
    best, score = order[0], 0.0
    for k in order[:_HOLD_TRIALS]:
        trial = _fit_fanned(
            ws, p, runs, corners, held | {k}, {j: f for j, f in fans.items() if j != k}, r
        )
        more = max(_held_points(*trial) - held_now, 1)
        if (length - _length(trial[0])) / more > score:
            best, score = k, (length - _length(trial[0])) / more
    return best


def _held_points(route: NDArray[np.float64], fitted: _Placed) -> int:
    """How many interior points of a :func:`clear_cuts` route are not waypoints of a fit."""
    return len(route) - 2 - sum(len(at) for at in fitted.values())


_HOLD_TRIALS = 4
"""Corners of a route over its length cap tried for a hold each round by :func:`clear_cuts`."""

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
    moved: tuple[int, list[int]] | None = None  # the last corner held moved out: where, its run
    for k in range(1, n - 1):
        fit = None
        if k not in held:
            fit = _fit_corner(ws, track, way, corners[k - 1 : k + 3], k + 1 == n - 1, stop, r)
        if fit is not None:
            way, track = fit
            out.append(way[None])
            fitted[k] = count
            count, stop, moved = count + 1, False, None
            continue
        # Held: the vehicle flies to the corner itself (or the run it stands for) and turns.
        # A corner on the boundary (the exact planner's) moves out as little as frees its leg.
        out_k = _outward(corners[k - 1 : k + 2])
        free = next(
            (
                d
                for d in _CUT_PUSHES_M
                if _held_free(
                    ws, track, way, corners[k] + d * out_k, corners[-1] if k + 2 == n else None
                )
            ),
            None,
        )
        if free is not None:
            kept = (corners[k] + free * out_k)[None]
            moved = (len(out), runs[k - 1])
        elif k > 1 and runs[k - 2] is runs[k - 1] and k - 1 not in fitted:
            continue  # the other half of a split corner put the run back already
        else:
            kept = p[runs[k - 1]]
            if (
                moved is not None
                and moved[1] is not runs[k - 1]
                and not _leg_free(ws, way, kept[0])
            ):
                # The held corner before stands where the legs of its run meet, and the leg from
                # there cuts this run's first bend: both runs go back (the input's legs).
                at, run = moved
                count += len(run) - 1
                out[at] = p[run]
            moved = None
        out.append(kept)
        count += len(kept)
        track = way = kept[-1]
        stop = True
    out.append(p[-1:])
    return np.vstack(out), fitted


def _held_free(
    ws: Workspace,
    track: NDArray[np.float64],
    way: NDArray[np.float64],
    c: NDArray[np.float64],
    goal: NDArray[np.float64] | None,
) -> bool:
    """Whether a corner held at ``c`` has free legs.

    From the waypoint ``way`` before it; the vehicle's track from where it turned for it
    (``track``: strictly free, as :func:`corner_stops` checks it); and on to the goal if
    ``goal`` is next.
    """
    if not _leg_free(ws, way, c):
        return False
    if track is not way and not ws.segments_free(track[None], c[None])[0]:
        return False
    return goal is None or _leg_free(ws, c, goal)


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


def _fans(ws: Workspace, corners: NDArray[np.float64], r: float) -> dict[int, _Fan]:
    """The corners of ``corners`` whose turn is shorter flown in parts, and how much shorter.

    A vehicle that turns ``θ`` at one corner costs about ``r (1 - cos θ)`` metres beyond it
    (:func:`clear_cuts`). Turning ``γ`` at a point before it, ``θ - 2γ`` at it and ``γ`` at a
    point after it costs three such small terms and the short detour to the two points: about
    half as much for ``γ`` near ``θ / 4``. The points lie outside the corner's legs (away from the
    zone it turns round), far enough from it that their waypoints are ``r`` apart
    (``r (2 cos γ - 1)`` metres, times :data:`_FAN_SPACING`) and within :data:`_FAN_LEG_SHARE` of
    each leg. Where one side has no room, or its track leg would cut the neighbouring corner (an
    S-bend: that leg touches the other zone), the point on the other side alone may still pay.
    Two corners that turn the same way less than :data:`_MERGE_SPAN` acceptance radii apart
    (a zone's cut-off corner) leave no room between them: they may become the one corner where
    their outer legs meet, fanned or not. For each corner the fan (both points, or either), the
    share of the turn in :data:`_FAN_SHARES` and the merge that give the shortest local
    waypoints are taken, where its track legs are free and the waypoints are shorter than the
    corners' own. Returns them by index into ``corners``.
    """
    out: dict[int, _Fan] = {}
    last = len(corners) - 1
    for k in range(1, last):
        a, v = corners[k - 1], corners[k]
        # How the neighbours may move out in their own fits (the start and goal stay).
        out_a = _outward(corners[k - 2 : k + 1]) if k > 1 else np.zeros(2)
        plain = [(v, 0, [a, v + r * _unit(v - a), corners[k + 1]])]
        if k + 1 < last and np.hypot(*(corners[k + 1] - v)) < _MERGE_SPAN * r:
            v2, b2 = corners[k + 1], corners[k + 2]
            meet = _legs_meet(a, v, v2, b2)
            if meet is not None and _turn(a, v, v2)[1] == _turn(v, v2, b2)[1]:
                ways = [a, v + r * _unit(v - a), v2 + r * _unit(v2 - v), b2]
                plain.append((meet, 1, ways))
        best: _Fan | None = None
        for c, swallow, ways0 in plain:
            b = corners[k + 1 + swallow]
            j = k + 1 + swallow
            out_b = _outward(corners[j - 1 : j + 2]) if j < last else np.zeros(2)
            one = _length(np.array(ways0))
            e1, e2 = _unit(c - a), _unit(b - c)
            turn, side = _turn(a, c, b)
            room_a = _FAN_LEG_SHARE * float(np.hypot(*(c - a)))
            room_b = _FAN_LEG_SHARE * float(np.hypot(*(b - c)))
            sides = _FAN_SIDES + (((False, False),) if swallow else ())
            for share, (before, after) in itertools.product(_FAN_SHARES, sides):
                g = share * turn
                gap = _FAN_SPACING * r * (2 * math.cos(g) - 1)
                if (before and gap > room_a) or (after and gap > room_b):
                    continue
                track = [a]
                if before:
                    track.append(c - gap * _rotate(e1, side * g))
                track.append(c)
                if after:
                    track.append(c + gap * _rotate(e2, -side * g))
                track.append(b)
                ways = [a] + [t + r * _unit(t - q) for q, t in itertools.pairwise(track[:-1])]
                gain = one - _length(np.array([*ways, b]))
                if gain <= (best.gain if best else 0.0):
                    continue
                pts = np.array(track[1:-1])
                if (
                    ws.segments_free(pts[:-1], pts[1:]).all()
                    and _free_after_push(ws, a, out_a, pts[0])
                    and _free_after_push(ws, b, out_b, pts[-1])
                ):
                    best = _Fan(pts[:before], c, pts[len(pts) - after :], swallow, gain)
        if best is not None:
            out[k] = best
    return out


def _turn(
    a: NDArray[np.float64], v: NDArray[np.float64], b: NDArray[np.float64]
) -> tuple[float, float]:
    """The turn at ``v`` of the path ``a → v → b``: radians (0 to π), and 1 left or -1 right."""
    e1, e2 = _unit(v - a), _unit(b - v)
    cross = float(e1[0] * e2[1] - e1[1] * e2[0])
    return math.atan2(abs(cross), float(e1 @ e2)), math.copysign(1.0, cross)


def _free_after_push(
    ws: Workspace, c: NDArray[np.float64], out: NDArray[np.float64], q: NDArray[np.float64]
) -> bool:
    """Whether the leg from corner ``c`` to ``q`` is free once ``c`` moves out along ``out``.

    Moves of :data:`_CUT_PUSHES_M` up to :data:`_FAN_PUSH_M` are tried: in an S-bend a fan's
    leg leans on the neighbouring corner, which its own fit then moves out as far
    (:func:`_fit_corner`).
    """
    return any(
        ws.segments_free((c + d * out)[None], q[None])[0] for d in _CUT_PUSHES_M if d <= _FAN_PUSH_M
    )


_FAN_PUSH_M = 0.2
"""Farthest move of a fan's neighbouring corner that :func:`_fans` counts on, metres."""


@dataclass(frozen=True)
class _Fan:
    """A corner flown in parts (:func:`_fans`).

    Track points before the corner, the corner, track points after it (metres), how many of the
    corners after it it stands for too (0 or 1: a merge), and how much shorter its local waypoints
    are than the corners' own (metres).
    """

    before: NDArray[np.float64]
    center: NDArray[np.float64]
    after: NDArray[np.float64]
    swallow: int
    gain: float

    @property
    def span(self) -> range:
        """Offsets of the corners it stands for, from its own."""
        return range(self.swallow + 1)


_FAN_SHARES = (0.2, 0.25, 0.3, 0.4)
"""Shares of a corner's turn tried for the turn at each point of its fan in :func:`_fans`."""

_MERGE_SPAN = 2.0
"""Two corners closer than this many acceptance radii may become one in :func:`_fans`."""

_FAN_SIDES = ((True, True), (True, False), (False, True))
"""The points of a fan (:func:`_fans`): before and after its corner, before only, after only."""

_FAN_SPACING = 1.1
"""The points of a fan (:func:`_fans`) lie this many times farther from their corner than their
waypoints' spacing of one acceptance radius needs (when the legs are long)."""

_FAN_LEG_SHARE = 1 / 3
"""Most share of each of a corner's legs that its fan's points (:func:`_fans`) may take: the
corners at either end of a leg may both be fanned."""


def _fanned(
    corners: NDArray[np.float64], fans: dict[int, _Fan]
) -> tuple[NDArray[np.float64], list[int]]:
    """``corners`` with each of ``fans`` flown in its parts; the corner each point comes from."""
    out, base = [], []
    k = 0
    while k < len(corners):
        fan = fans.get(k)
        pts = corners[k][None] if fan is None else np.vstack([fan.before, fan.center, fan.after])
        out.append(pts)
        base.extend([k] * len(pts))
        k += 1 if fan is None else 1 + fan.swallow
    return np.vstack(out), base


def _rotate(d: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    """``d`` turned ``angle`` radians anticlockwise."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])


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
