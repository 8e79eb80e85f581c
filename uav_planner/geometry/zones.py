"""The zones of a workspace: their polygons in metres and the checks of rings and circles.

Also the area a mission without a fence is planned in (:func:`default_area`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TypeAlias

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.validation import explain_validity

from ..errors import MissionError
from ..mission import GeoCircle, GeoZone, LatLon, Mission
from .frames import FRAME_RANGE_M, MAX_DISTANCE_M, LocalFrame
from .freespace import circle

Zone: TypeAlias = "Polygon | tuple[tuple[float, float], float]"
"""A no-fly zone in local metres: a shapely polygon, or a circle ``((east, north), radius)``."""


def zone_polygons(zones: Sequence[Zone], frame: LocalFrame) -> list[Polygon]:
    """Zones as polygons, metres (circles circumscribed, so the chords clear the circle).

    A circle's vertices keep their true bearings (:func:`~.freespace.circle`); the centres are
    converted in one call.

    Raises
    ------
    MissionError
        A zone is not a valid polygon of positive area, nor a circle with a finite centre and a
        radius above 0 and at most :data:`MAX_DISTANCE_M`.
    """
    shapes: list[Polygon | None] = []
    circles: list[tuple[int, float, float, float]] = []
    for zone in zones:
        if isinstance(zone, Polygon):
            if zone.is_empty or not zone.is_valid or zone.area <= 0:
                raise MissionError(
                    "zone", "not a valid polygon of positive area", "fix its vertices"
                )
            shapes.append(zone)
            continue
        try:
            (x, y), r = zone
            x, y, r = float(x), float(y), float(r)
        except (TypeError, ValueError):
            raise MissionError(
                "zone", f"expected a shapely Polygon or ((east, north), radius), got {zone!r}"
            ) from None
        if not (math.isfinite(x) and math.isfinite(y) and r > 0 and math.isfinite(r)):
            raise MissionError(
                "zone", f"a circle needs a finite centre and radius > 0, got {zone!r}"
            )
        circles.append((len(shapes), x, y, circle_radius("zone", r)))
        shapes.append(None)
    if circles:
        at = np.array([(x, y) for _, x, y, _ in circles])
        near = np.hypot(*at.T) <= FRAME_RANGE_M  # further out the frame converts nothing
        north = np.zeros(len(at))
        north[near] = frame.north_rad(frame.to_geo(at[near]))
        for (k, x, y, r), turn in zip(circles, north.tolist(), strict=True):
            shapes[k] = circle((x, y), r, outside=True, north_rad=turn)
    return [shape for shape in shapes if shape is not None]


def ring_problem(pts: Sequence[tuple[float, float]]) -> tuple[str, str] | None:
    """What makes ``pts`` (an open ring, any planar coordinates) no polygon, with a hint; or None.

    A polygon has ≥ 3 distinct vertices, is simple (no self-intersection) and has an area.
    """
    return ring_problems([pts])[0]


def ring_problems(
    rings: Sequence[Sequence[tuple[float, float]]],
) -> list[tuple[str, str] | None]:
    """:func:`ring_problem` of each ring, with shapely's vectorised predicates.

    A file of thousands of zones is then a few calls, not thousands.
    """
    out: list[tuple[str, str] | None] = [None] * len(rings)
    distinct = [len(set(r)) for r in rings]
    whole = [k for k, n in enumerate(distinct) if n >= 3]
    for k, n in enumerate(distinct):
        if n < 3:
            out[k] = (f"polygon has {n} distinct vertices, needs at least 3", "")
    if not whole:
        return out
    xy = np.array([p for k in whole for p in rings[k]], dtype=np.float64)
    index = np.repeat(np.arange(len(whole)), [len(rings[k]) for k in whole])
    points = shapely.multipoints(xy, indices=index)
    # Collinear within rounding (not only exactly): a sliver narrower than 1e-9 of the
    # polygon's size has no usable area. The hull, unlike the signed area, is not fooled by a
    # symmetric bow-tie.
    xmin, ymin, xmax, ymax = shapely.bounds(points).T
    flat = shapely.area(shapely.convex_hull(points)) <= 1e-9 * (
        (xmax - xmin) ** 2 + (ymax - ymin) ** 2
    )
    polys = shapely.polygons(shapely.linearrings(xy, indices=index))
    valid = shapely.is_valid(polys)
    for j, k in enumerate(whole):
        if flat[j]:
            out[k] = ("polygon has zero area (its vertices are collinear)", "")
        elif not valid[j]:
            out[k] = (
                f"polygon is not simple: {explain_validity(polys[j])}",
                "reorder the vertices so that its edges do not cross",
            )
    return out


def check_zone(zone: GeoZone) -> None:
    """Raise unless ``zone`` (WGS84) is a polygon or a circle the readers would take.

    The vertices or the centre are latitudes and longitudes; a ring is a polygon
    (:func:`ring_problem`); a radius is above 0 and at most :data:`MAX_DISTANCE_M`.

    Raises
    ------
    MissionError
        Saying what is wrong with it.
    """
    pts = [zone.center] if isinstance(zone, GeoCircle) else list(zone)
    for lat, lon in pts:
        if not (abs(lat) <= 90 and abs(lon) <= 180):
            raise MissionError("zone", f"({lat:g}, {lon:g}) is not a latitude and longitude")
    if isinstance(zone, GeoCircle):
        circle_radius("zone", zone.radius_m)
        return
    problem = ring_problem([(float(lon), float(lat)) for lat, lon in pts])
    if problem is not None:
        raise MissionError("zone", *problem)


def circle_radius(where: str, r: float) -> float:
    """A circle's radius, metres, refused above :data:`MAX_DISTANCE_M` as the readers do.

    Far larger circles have polygons of NaN area (above ~1e154 m), which would leave them out.
    """
    if not 0 < r <= MAX_DISTANCE_M:
        raise MissionError(
            where, f"a circle's radius must be above 0 and at most {MAX_DISTANCE_M:g} m, got {r:g}"
        )
    return r


DEFAULT_AREA_MARGIN = 0.25
"""Without a fence, the planning area is the bounding box of the mission and its zones grown by
this share of its larger side on every side (at least :data:`DEFAULT_AREA_MIN_MARGIN_M`)."""
DEFAULT_AREA_MIN_MARGIN_M = 50.0
"""The least margin of the planning area without a fence, metres."""


def default_area(points: Sequence[LatLon], zones: Sequence[Polygon]) -> tuple[Polygon, float]:
    """Without a fence: the area to plan in, and its margin in metres.

    The bounding box of ``points`` (local metres: home, goal and every position of the mission)
    and ``zones``, grown by :data:`DEFAULT_AREA_MARGIN` of its larger side (at least
    :data:`DEFAULT_AREA_MIN_MARGIN_M`) on every side.
    """
    xmin, ymin, xmax, ymax = shapely.union_all([*zones, *(Point(p) for p in points)]).bounds
    margin = max(DEFAULT_AREA_MIN_MARGIN_M, DEFAULT_AREA_MARGIN * max(xmax - xmin, ymax - ymin))
    return shapely.box(xmin - margin, ymin - margin, xmax + margin, ymax + margin), margin


def mission_points(mission: Mission, frame: LocalFrame) -> list[LatLon]:
    """Home, the goal and every positioned item of ``mission``, in ``frame``'s metres."""
    geo = [mission.home, mission.goal]
    geo += [(e.item.lat, e.item.lon) for e in mission.entries if e.item.has_position]
    xy = frame.to_local(np.asarray(geo, dtype=np.float64))
    return [(float(x), float(y)) for x, y in xy]
