"""Seeded survey areas with no-fly zones inside, for the survey benchmark and tests.

An area is convex (a rotated rectangle or the hull of random points) or concave (an L or a
rectangle with a notch), of a given size; its zones are buildings (rotated rectangles), masts and
trees (circles) and, on some maps, a no-fly strip across the whole area (a power line). Positions
are local metres; :meth:`SurveyMap.geo` gives the WGS84 rings and circles that
:func:`~uav_planner.planning.survey.survey` takes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Point, Polygon, box
from shapely.geometry.base import BaseGeometry

from ..geometry.frames import LocalFrame
from ..mission import GeoCircle, LatLon, Ring
from ..planning.camera import CameraCalc

ORIGIN = (47.397742, 8.545594)
"""Where the maps are placed on the globe (the PX4 SITL home), degrees."""

BENCH_CAMERA = CameraCalc.from_sensor(
    sensor_width_mm=6.29,
    sensor_height_mm=4.55,
    image_width_px=4056,
    image_height_px=3040,
    focal_length_mm=6.0,
    side_overlap_pct=70.0,
    frontal_overlap_pct=75.0,
    distance_to_surface_m=80.0,
)
"""The benchmark's camera: a 6.29 × 4.55 mm sensor, a 6 mm lens and 4056 × 3040 px images at
80 m (GSD 2.07 cm/px), 70 % side and 75 % frontal overlap: spacing 25.2 m, a photo every 15.7 m."""


@dataclass(frozen=True)
class SurveyMap:
    """A survey area with zones, local metres around :data:`ORIGIN`.

    Attributes
    ----------
    area
        The survey polygon.
    buildings
        Polygonal zones (buildings, and the strip when there is one).
    circles
        Circular zones ``((east, north), radius)``: masts and trees.
    convex
        Whether the area is convex.
    strip
        Whether a no-fly strip crosses the area.
    """

    area: Polygon
    buildings: tuple[Polygon, ...]
    circles: tuple[tuple[tuple[float, float], float], ...]
    convex: bool
    strip: bool

    @property
    def zone_count(self) -> int:
        """Number of zones."""
        return len(self.buildings) + len(self.circles)

    def geo(self) -> tuple[list[LatLon], list[Ring | GeoCircle]]:
        """The area's ring and the zones in WGS84 degrees."""
        frame = LocalFrame(*ORIGIN)

        def ring(p: Polygon) -> Ring:
            return tuple(
                (float(a), float(b)) for a, b in frame.to_geo(np.asarray(p.exterior.coords)[:-1])
            )

        zones: list[Ring | GeoCircle] = [ring(b) for b in self.buildings]
        for c, r in self.circles:
            lat, lon = frame.to_geo(np.asarray(c))
            zones.append(GeoCircle((float(lat), float(lon)), r))
        return list(ring(self.area)), zones


def _area(rng: np.random.Generator, size_m2: float, convex: bool) -> Polygon:
    if convex:
        if rng.random() < 0.5:
            aspect = rng.uniform(1.0, 2.5)
            w = math.sqrt(size_m2 * aspect)
            shape = box(-w / 2, -size_m2 / w / 2, w / 2, size_m2 / w / 2)
        else:
            pts = rng.normal(size=(12, 2)) * [rng.uniform(1, 2), 1.0]
            shape = shapely.convex_hull(shapely.multipoints(pts))
    else:
        w = math.sqrt(size_m2 * 1.6)
        h = w / 1.2
        full = box(-w / 2, -h / 2, w / 2, h / 2)
        if rng.random() < 0.5:  # an L
            cut = box(rng.uniform(0, 0.2) * w, rng.uniform(-0.1, 0.2) * h, w, h)
        else:  # a notch into one side
            cut = box(-0.15 * w, rng.uniform(-0.1, 0.1) * h, 0.15 * w, h)
        shape = full.difference(cut)
    shape = affinity.rotate(shape, rng.uniform(0, 180), origin=(0, 0))
    return affinity.scale(shape, *(2 * [math.sqrt(size_m2 / shape.area)]), origin=(0, 0))


def survey_map(seed: int, *, size_km2: float, zones: int, strip: bool, convex: bool) -> SurveyMap:
    """A seeded survey area of ``size_km2`` with ``zones`` zones inside (one the strip)."""
    rng = np.random.default_rng(seed)
    area = _area(rng, size_km2 * 1e6, convex)
    inner = area.buffer(-20.0)
    xmin, ymin, xmax, ymax = area.bounds
    buildings: list[Polygon] = []
    circles: list[tuple[tuple[float, float], float]] = []
    taken: BaseGeometry = Polygon()
    if strip and zones:
        c = np.asarray(inner.representative_point().coords[0])
        a = rng.uniform(0, math.pi)
        d = np.array([math.cos(a), math.sin(a)]) * (xmax - xmin + ymax - ymin)
        line = shapely.linestrings([c - d, c + d]).buffer(rng.uniform(5, 10), cap_style="flat")
        band = line.intersection(area)
        buildings.append(max(shapely.get_parts(band), key=lambda g: g.area))
        taken = band.buffer(15.0)
    while len(buildings) + len(circles) < zones:
        p = Point(rng.uniform(xmin, xmax), rng.uniform(ymin, ymax))
        if not inner.contains(p) or taken.contains(p):
            continue
        kind = rng.random()
        if kind < 0.5:
            w, h = rng.uniform(8, 40, 2)
            shape = affinity.rotate(
                box(p.x - w / 2, p.y - h / 2, p.x + w / 2, p.y + h / 2), rng.uniform(0, 90)
            )
        else:
            r = float(rng.uniform(1.5, 4.0) if kind < 0.7 else rng.uniform(3.0, 10.0))
            shape = p.buffer(r)
        if not inner.contains(shape) or shape.buffer(12.0).intersects(taken):
            continue
        if shape.geom_type == "Polygon" and kind < 0.5:
            buildings.append(shape)
        else:
            circles.append(((p.x, p.y), r))
        taken = taken.union(shape.buffer(12.0))
    return SurveyMap(area, tuple(buildings), tuple(circles), convex, strip and zones > 0)
