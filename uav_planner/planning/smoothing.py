"""Path smoothing: shortcutting, corner rounding, flyable leg lengths, corner cuts, densification.

Each shortcut, rounding, merging and moving step is re-checked exactly against the workspace.
This module holds the options, corner rounding, densification and :func:`smooth`, which runs the
steps in turn; pulling the path taut is :mod:`.taut`, fitting the waypoints to the autopilot's
acceptance radius :mod:`.waypoints`.

An autopilot moves on to the next waypoint once it is within the acceptance radius of the current
one, and brakes or skips on legs shorter than that. So the arcs that round the corners are cut into
chords no shorter than the acceptance radius, and the short legs that remain (between two arcs,
or between vertices of the raw path) are merged away where the merged legs stay free. And since
the vehicle cuts each corner, and a taut route touches the clearance at its corners, each
waypoint is then placed beyond its corner (:func:`~.waypoints.clear_cuts`): the vehicle turns at
the corner itself, and its track is the taut route rather than a cut into the clearance.

Shortcuts and arcs never lengthen the input (a shortcut obeys the triangle inequality; an arc is
shorter than the two tangent legs it replaces); the corner cuts cost about ``2 R sin²(θ/2)`` per
corner of turn ``θ`` (``R`` the acceptance radius), at most
:attr:`SmoothingOptions.cut_length_ratio` of the taut path in all. Nothing leaves free space
(every new leg is checked with :meth:`Workspace.segments_free`; a corner whose arc would leave it
stays sharp, one with no room for its cut is held, :func:`~.waypoints.corner_stops`).
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import OptionsError
from ..geometry.workspace import Workspace
from ..items import DEFAULT_ACCEPTANCE_RADIUS_M, DEFAULT_TURN_RADIUS_M
from .taut import _LEAST_CUT_M, _length, shortcut, tauten
from .waypoints import clear_cuts, merge_short_legs

log = logging.getLogger(__name__)

MAX_WAYPOINTS = 50_000
"""Default cap on the points of a smoothed route (MAVLink counts mission items in 16 bits)."""


@dataclass(frozen=True)
class SmoothingOptions:
    """Smoothing parameters (metres).

    Attributes
    ----------
    turn_radius_m
        Radius of the arcs that replace corners; a corner whose legs are too short for it gets
        the largest radius that fits. 0 keeps the corners sharp.
    arc_spacing_m
        Longest chord of a rounded corner, unless that is shorter than the acceptance radius.
    acceptance_radius_m
        The autopilot's waypoint acceptance radius: no two consecutive waypoints closer than
        this (arcs get fewer, longer chords; short legs are merged where the merged legs stay
        free). 0 allows any leg.
    waypoint_spacing_m
        Longest leg between mission waypoints after densification (``None``: no densification);
        at least twice the acceptance radius, so that no split leg is shorter than it.
    cut_length_ratio
        Longest route, over the length of the taut path, that fitting the corners to the
        vehicle's cut (:func:`~.waypoints.clear_cuts`) may make; the corners it would cost most
        to fit beyond that are held instead (:func:`~.waypoints.corner_stops`). At least 1.
    max_waypoints
        Most points a smoothed route may have, arcs and densification included; a route that
        would need more is refused (:class:`~uav_planner.errors.OptionsError`) before the memory
        is allocated.

    Raises
    ------
    OptionsError
        A value is NaN, infinite or out of range (also a :class:`ValueError`).
    """

    turn_radius_m: float = DEFAULT_TURN_RADIUS_M
    arc_spacing_m: float = 2.0
    acceptance_radius_m: float = DEFAULT_ACCEPTANCE_RADIUS_M
    waypoint_spacing_m: float | None = None
    cut_length_ratio: float = 1.01
    max_waypoints: int = MAX_WAYPOINTS

    def __post_init__(self) -> None:
        if not (math.isfinite(self.turn_radius_m) and self.turn_radius_m >= 0):
            raise OptionsError(f"turn radius must be a finite ≥ 0 m, got {self.turn_radius_m}")
        if not (math.isfinite(self.arc_spacing_m) and self.arc_spacing_m > 0):
            raise OptionsError(f"arc spacing must be a finite > 0 m, got {self.arc_spacing_m}")
        r = self.acceptance_radius_m
        if not (math.isfinite(r) and r >= 0):
            raise OptionsError(f"acceptance radius must be a finite ≥ 0 m, got {r}")
        w = self.waypoint_spacing_m
        if w is not None and not (math.isfinite(w) and w > 0):
            raise OptionsError(f"waypoint spacing must be a finite > 0 m, got {w}")
        if w is not None and w < 2 * r:
            raise OptionsError(
                f"waypoint spacing {w:g} m is less than twice the acceptance radius {r:g} m: "
                "split legs could be shorter than the radius, and the autopilot would skip "
                f"waypoints (use a spacing of at least {2 * r:g} m)"
            )
        c = self.cut_length_ratio
        if not (math.isfinite(c) and c >= 1):
            raise OptionsError(f"cut length ratio must be a finite ≥ 1, got {c}")
        if isinstance(self.max_waypoints, bool) or not (
            isinstance(self.max_waypoints, int) and self.max_waypoints >= 2
        ):
            raise OptionsError(f"max_waypoints must be an integer ≥ 2, got {self.max_waypoints!r}")


def _refuse_count(count: int, limit: int, what: str, hint: str = "") -> None:
    """Raise :class:`OptionsError` if ``count`` points exceed ``limit``; ``what`` names the cause."""
    if count > limit:
        raise OptionsError(
            f"{what} would make {count} waypoints, more than max_waypoints = {limit}"
            + (f" ({hint})" if hint else "")
        )


def _arc(
    a: NDArray[np.float64],
    v: NDArray[np.float64],
    b: NDArray[np.float64],
    radius: float,
    spacing: float,
    max_points: int = MAX_WAYPOINTS,
    min_chord: float = 0.0,
) -> NDArray[np.float64] | None:
    """Points of the arc of ``radius`` tangent to legs v→a and v→b, from the a-side to the b-side.

    Chords are at most ``spacing`` long, unless that would make them shorter than ``min_chord``
    (metres): then there are as many chords as ``min_chord`` allows, at least one.

    Raises
    ------
    OptionsError
        The arc would have more than ``max_points`` points.
    """
    u1 = (a - v) / np.hypot(*(a - v))
    u2 = (b - v) / np.hypot(*(b - v))
    cos = float(np.clip(u1 @ u2, -1.0, 1.0))
    interior = math.acos(cos)  # angle at the vertex between the legs
    if interior < 1e-6 or math.pi - interior < 1e-6:
        return None
    t = radius / math.tan(interior / 2)
    p1, p2 = v + u1 * t, v + u2 * t
    bis = (u1 + u2) / np.hypot(*(u1 + u2))
    center = v + bis * radius / math.sin(interior / 2)
    a1 = math.atan2(*(p1 - center)[::-1])
    a2 = math.atan2(*(p2 - center)[::-1])
    sweep = (a2 - a1 + math.pi) % (2 * math.pi) - math.pi
    k = max(2, math.ceil(abs(sweep) * radius / spacing) + 1)
    if min_chord > 0:
        # The most chords of length ≥ min_chord: 2 r sin(sweep / 2n) ≥ min_chord.
        most = (
            abs(sweep) / (2 * math.asin(min_chord / (2 * radius))) if min_chord < 2 * radius else 1
        )
        k = max(2, min(k, math.floor(most + 1e-9) + 1))
    _refuse_count(
        k, max_points, f"a {radius:g} m corner at an arc spacing (arc_spacing_m) of {spacing:g} m"
    )
    ang = a1 + np.linspace(0.0, sweep, k)
    return np.stack([center[0] + radius * np.cos(ang), center[1] + radius * np.sin(ang)], 1)


def round_corners(
    ws: Workspace,
    path: ArrayLike,
    turn_radius_m: float,
    arc_spacing_m: float = 2.0,
    *,
    max_points: int = MAX_WAYPOINTS,
    min_chord_m: float = 0.0,
    deadline: float | None = None,
) -> NDArray[np.float64]:
    """Replace each interior vertex by a circular arc tangent to both legs.

    The arc's chords are at most ``arc_spacing_m`` long, and no shorter than ``min_chord_m``
    (metres), which wins.

    The radius is ``turn_radius_m`` or less where the legs are short (each tangent point stays
    within half of its leg); a corner whose radius would be below :data:`~.taut._LEAST_CUT_M` stays
    sharp. An arc whose chords (or links to its neighbours) are not free is retried at half the
    radius, twice, and else the corner stays sharp. Once ``deadline`` (a :func:`time.perf_counter`
    value, seconds) has passed, the remaining corners stay sharp.

    Raises
    ------
    OptionsError
        The rounded path would have more than ``max_points`` points (``arc_spacing_m`` too fine
        for ``turn_radius_m``).
    """
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(p) <= 2 or turn_radius_m <= 0:
        return p.copy()
    out: list[NDArray[np.float64]] = [p[:1]]
    count = 1
    for k in range(1, len(p) - 1):
        a, v, b = out[-1][-1], p[k], p[k + 1]
        la, lb = float(np.hypot(*(a - v))), float(np.hypot(*(b - v)))
        if la < 1e-9 or lb < 1e-9:
            continue
        if deadline is not None and time.perf_counter() >= deadline:
            log.info("time budget spent: %d corners left unrounded", len(p) - 1 - k)
            out.append(p[k:-1])
            count += len(p) - 1 - k
            break
        u1, u2 = (a - v) / la, (b - v) / lb
        half = math.acos(float(np.clip(u1 @ u2, -1.0, 1.0))) / 2
        if half < 1e-6 or math.pi / 2 - half < 1e-6:
            out.append(v[None])
            continue
        # Largest radius whose tangent points fit: within the whole leg on the side already
        # rounded, within half of the leg that the next corner shares.
        r = min(turn_radius_m, min(la, lb / 2) * math.tan(half))
        if r < _LEAST_CUT_M:
            out.append(v[None])
            continue
        placed = None
        for _ in range(3):
            arc = _arc(a, v, b, r, arc_spacing_m, max_points, min_chord_m)
            if arc is not None:
                chain = np.vstack([a[None], arc])
                if ws.segments_free(chain[:-1], chain[1:]).all():
                    placed = arc
                    break
            r /= 2
        out.append(placed if placed is not None else v[None])
        count += len(out[-1])
        _refuse_count(
            count,
            max_points,
            f"rounding corners at an arc spacing (arc_spacing_m) of {arc_spacing_m:g} m",
        )
    out.append(p[-1:])
    q = np.vstack(out)
    # The last arc must also reach the goal freely; else fall back to the input's last corner.
    if not ws.segments_free(q[-2:-1], q[-1:]).all():
        return p.copy()
    return q


def densify(
    path: ArrayLike, spacing_m: float, *, max_points: int = MAX_WAYPOINTS
) -> NDArray[np.float64]:
    """Insert points so that no leg is longer than ``spacing_m`` metres.

    A leg that is split gives parts of at least half the spacing.

    Raises
    ------
    OptionsError
        The result would have more than ``max_points`` points; counted before any is made.
    """
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    legs = [float(np.hypot(*(b - a))) for a, b in itertools.pairwise(p)]
    parts = [max(1, math.ceil(length / spacing_m)) for length in legs]
    route = sum(legs)
    _refuse_count(
        1 + sum(parts),
        max_points,
        f"a waypoint spacing (waypoint_spacing_m, --waypoint-spacing) of {spacing_m:g} m on this "
        f"{route:.0f} m route",
        f"use a waypoint spacing of at least {route / (max_points - 1):.3g} m",
    )
    out = [p[:1]]
    for (a, b), k in zip(itertools.pairwise(p), parts, strict=True):
        out.append(a + (b - a) * (np.arange(1, k + 1)[:, None] / k))
    return np.vstack(out)


def smooth(
    ws: Workspace,
    path: ArrayLike,
    options: SmoothingOptions | None = None,
    *,
    deadline: float | None = None,
) -> NDArray[np.float64]:
    """Shortcut, round corners, merge short legs, fit the cuts and densify ``path`` (metres).

    The corners are fitted to the vehicle's cut by :func:`~.waypoints.clear_cuts`; densifying is
    optional. Every step is checked exactly. ``deadline`` (a :func:`time.perf_counter` value,
    seconds) bounds the optional steps: the corners not yet rounded when it passes are left
    sharp, and where it has passed once legs are merged, the waypoints stay on the
    corners (the vehicle turns at them within its acceptance radius, and
    :func:`~.waypoints.corner_stops` holds it where that cut would enter a zone); legs are still
    merged and densified as asked; where it passes while the corners are fitted to a length cap,
    the costliest are held at once (:func:`~.waypoints.clear_cuts`).

    Raises
    ------
    OptionsError
        The smoothed route would have more than ``options.max_waypoints`` points.
    """
    opts = options or SmoothingOptions()
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(p) < 2:
        return p.copy()
    taut = tauten(ws, shortcut(ws, p))
    q = taut
    if deadline is None or time.perf_counter() < deadline:
        q = round_corners(
            ws,
            q,
            opts.turn_radius_m,
            opts.arc_spacing_m,
            max_points=opts.max_waypoints,
            min_chord_m=opts.acceptance_radius_m,
            deadline=deadline,
        )
    else:
        log.info("time budget spent: corners of the %d-point route left unrounded", len(q))
    if opts.acceptance_radius_m > 0:
        q = merge_short_legs(ws, q, opts.acceptance_radius_m)
        if deadline is None or time.perf_counter() < deadline:
            cap = opts.cut_length_ratio * _length(taut)
            q = clear_cuts(ws, q, opts.acceptance_radius_m, max_length_m=cap, deadline=deadline)
    if opts.waypoint_spacing_m is not None:
        q = densify(q, opts.waypoint_spacing_m, max_points=opts.max_waypoints)
    return q
