"""The photos of a planned survey, their count as QGroundControl gives it, and their coverage.

The photos are placed where the autopilot takes them along the flown path: one at each start and
stop of the distance trigger (``DO_SET_CAM_TRIGG_DIST`` with "one image now"), one every trigger
distance while it runs, one per capture of hover and capture. Coverage is the union of their
rectangles (:func:`covered_by`), computed apart from the planning.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from .coverage import CoveragePath, PointKind


def heading(path: NDArray[np.float64], i: int) -> float:
    """The direction of the leg from point ``i`` (into it, at the last), radians from east."""
    j = min(i + 1, len(path) - 1)
    a, b = (path[i - 1], path[i]) if j == i else (path[i], path[j])
    return math.atan2(b[1] - a[1], b[0] - a[0])


def distance_photos(
    path: NDArray[np.float64], runs: list[tuple[int, int]], d: float
) -> list[tuple[NDArray[np.float64], float, int]]:
    """Photos of the distance trigger: one at each start and stop, one every ``d`` metres between.

    Each is ``(position, heading, leg)``: the heading of its leg (radians from east) and the
    leg's index in ``path`` (−1 for the start and stop photos). A run that starts where the
    previous one stopped (QGC's restart at an entry) counts afresh from there, as the autopilot.
    """
    out: list[tuple[NDArray[np.float64], float, int]] = []
    for i, j in runs:
        out.append((path[i], heading(path, i), -1))
        carry = 0.0
        for k in range(i, j):
            a, b = path[k], path[k + 1]
            leg = float(np.hypot(*(b - a)))
            if leg <= 0:
                continue
            towards = math.atan2(b[1] - a[1], b[0] - a[0])
            out += [
                (a + (b - a) * (t / leg), towards, k) for t in np.arange(d - carry, leg + 1e-9, d)
            ]
            carry = (carry + leg) % d
        out.append((path[j], heading(path, max(j - 1, i)), -1))
    return out


def covered_by(
    photos: list[tuple[NDArray[np.float64], float, int]],
    passes: list[CoveragePath],
    across_m: float,
    along_m: float,
) -> BaseGeometry:
    """Union of the photos' rectangles, ``across_m`` by ``along_m`` metres, oriented to the leg.

    Photos on one leg (the same leg id ≥ 0) are joined into one rectangle from the first to the
    last: ``along_m`` is never shorter than the distance between them, so it is the same union.
    Without photos: the transects' strips ``across_m`` wide.
    """
    w, f = across_m / 2, along_m / 2
    if not photos:
        segs = np.concatenate([p.transects for p in passes])
        return shapely.union_all(shapely.buffer(shapely.linestrings(segs), w, cap_style="flat"))
    groups: list[tuple[NDArray[np.float64], NDArray[np.float64], float]] = []
    for n, (p, h, leg) in enumerate(photos):
        if n and leg >= 0 and leg == photos[n - 1][2]:
            groups[-1] = (groups[-1][0], p, h)
        else:
            groups.append((p, p, h))
    a = np.asarray([g[0] for g in groups])
    b = np.asarray([g[1] for g in groups])
    heading = np.asarray([g[2] for g in groups])
    u = np.stack([np.cos(heading), np.sin(heading)], axis=1)
    v = np.stack([-u[:, 1], u[:, 0]], axis=1)
    corners = np.stack(
        [a - f * u - w * v, b + f * u - w * v, b + f * u + w * v, a - f * u + w * v], axis=1
    )
    return shapely.union_all(shapely.polygons(corners))


def qgc_shots(
    passes: list[CoveragePath], trigger_distance_m: float, *, hover: bool, in_turnaround: bool
) -> int:
    """QGroundControl's ``CameraShots`` count of the passes (``_recalcCameraShots``).

    Per transect (a polyline's rows together) the ceiling of its length over the trigger
    distance; per cell, of its path's
    length, when the camera triggers in the turnarounds; the photo points with hover and capture.
    """
    d = trigger_distance_m
    if d <= 0:
        return 0
    total = 0
    for p in passes:
        if hover:
            total += int(np.isin(p.kinds, (PointKind.ENTRY, PointKind.EXIT, PointKind.HOVER)).sum())
        elif in_turnaround:
            for c in np.unique(p.cells):
                pts = p.points[p.cells == c]
                total += math.ceil(float(np.hypot(*np.diff(pts, axis=0).T).sum()) / d)
        else:
            rows = p.transects
            lengths = np.hypot(*(rows[:, 1] - rows[:, 0]).T)
            # A polyline transect's rows (each exit the next entry) count as one transect.
            starts = np.concatenate([[True], np.hypot(*(rows[1:, 0] - rows[:-1, 1]).T) >= 1e-9])
            per = np.add.reduceat(lengths, np.flatnonzero(starts)) if len(rows) else lengths
            total += int(np.ceil(per / d).sum())
    return total
