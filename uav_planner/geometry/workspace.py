"""The free space of a mission in local metres, with exact vectorised queries for the planners.

Free space = the fence (union of inclusion polygons and circles) shrunk by the clearance, minus
every no-fly zone grown by the clearance. Curved offsets are polygons whose chords lie outside the
true offset curve, so the clearance is kept everywhere, not only at the vertices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

from ..errors import MissionError, PlanningError
from ..mission import GeoCircle, Mission
from .frames import LocalFrame
from .kernels import EdgeGrid, build_edge_grid, points_free_many, segments_free_many

_QUAD_SEGS = 4
"""Segments per quarter circle in clearance offsets and circles."""

_CHORD_FACTOR = 1.0 / math.cos(math.pi / (4 * _QUAD_SEGS))
"""Growing an offset radius by this makes the chords of its polygon clear the true curve."""

PLANNING_MARGIN_M = 0.05
"""Planners keep this much more than the clearance, metres, so that a path that grazes a zone
still passes the final check after its coordinates are rounded to the 1e-7° of MISSION_ITEM_INT
(about 1 cm)."""


def _circle(center: tuple[float, float], radius: float, *, outside: bool) -> Polygon:
    """A circle as a polygon: circumscribed when ``outside`` (for exclusions), else inscribed."""
    r = radius * _CHORD_FACTOR if outside else radius
    return Point(center).buffer(r, quad_segs=_QUAD_SEGS)


def _offset(geom: BaseGeometry, distance: float) -> BaseGeometry:
    """Grow (``distance`` > 0) or shrink a geometry, keeping chords outside the true offset."""
    if distance == 0:
        return geom
    return geom.buffer(distance * _CHORD_FACTOR, quad_segs=_QUAD_SEGS)


def _boundary_edges(geom: BaseGeometry) -> NDArray[np.float64]:
    """All boundary edges of a (multi)polygon as ``(E, 4)`` rows ``x1, y1, x2, y2``."""
    rings = []
    for poly in getattr(geom, "geoms", [geom]):
        if poly.is_empty:
            continue
        rings.append(np.asarray(poly.exterior.coords))
        rings.extend(np.asarray(r.coords) for r in poly.interiors)
    if not rings:
        return np.zeros((0, 4))
    return np.concatenate([np.hstack([r[:-1], r[1:]]) for r in rings])


@dataclass(eq=False)
class Workspace:
    """A mission's geometry in local ENU metres.

    Attributes
    ----------
    frame
        The local frame (origin, WGS84 ⇄ metres).
    fence
        The flyable area before clearance (union of inclusion polygons and circles).
    no_fly
        Each exclusion zone as a polygon, before clearance, in mission order (circles last).
    free
        The free space: ``fence`` shrunk by the clearance minus ``no_fly`` grown by it. The final
        safety check (:meth:`validate_path`) uses this.
    planning_free
        ``free`` shrunk by :data:`PLANNING_MARGIN_M`: what the planners' queries
        (:meth:`points_free`, :meth:`segments_free`) and the raster see.
    start, goal
        ``(2,)`` start and goal, metres.
    clearance_m
        The clearance used, metres.
    grid
        The edge grid behind the JIT-compiled queries.
    """

    frame: LocalFrame
    fence: BaseGeometry
    no_fly: list[Polygon]
    free: BaseGeometry
    planning_free: BaseGeometry
    start: NDArray[np.float64]
    goal: NDArray[np.float64]
    clearance_m: float
    grid: EdgeGrid = field(repr=False)

    @classmethod
    def from_mission(cls, mission: Mission) -> Workspace:
        """Project a mission to local metres and build its free space.

        Raises
        ------
        MissionError
            No area to fly in, or the start or goal is not in free space.
        """
        frame = LocalFrame(*mission.frame_origin)
        fence_parts: list[BaseGeometry] = [
            Polygon(frame.to_local(np.asarray(ring))) for ring in mission.fence
        ]
        fence_parts += [_local_circle(frame, c, outside=False) for c in mission.fence_circles]
        no_fly = [Polygon(frame.to_local(np.asarray(ring))) for ring in mission.no_fly]
        no_fly += [_local_circle(frame, c, outside=True) for c in mission.no_fly_circles]
        start = np.array(frame.point_to_local(mission.home))
        goal = np.array(frame.point_to_local(mission.goal))
        if fence_parts:
            fence = shapely.union_all(fence_parts)
        elif no_fly:
            fence = _default_area([start, goal], no_fly)
        else:
            raise MissionError(
                "fence",
                "no geofence and no no-fly zones, so nothing bounds the area",
                "add an inclusion geofence polygon",
            )
        return cls.from_local(frame, fence, no_fly, start, goal, mission.clearance_m)

    @classmethod
    def from_local(
        cls,
        frame: LocalFrame,
        fence: BaseGeometry,
        no_fly: list[Polygon],
        start: ArrayLike,
        goal: ArrayLike,
        clearance_m: float = 0.0,
    ) -> Workspace:
        """Build a workspace from geometry already in local metres.

        Raises
        ------
        MissionError
            As :meth:`from_mission`.
        """
        free = _free_space(fence, no_fly, clearance_m)
        planning_free = _free_space(fence, no_fly, clearance_m + PLANNING_MARGIN_M)
        if planning_free.is_empty:
            raise MissionError(
                "fence",
                f"no free space is left inside the fence with clearance {clearance_m:g} m",
                "lower the clearance or shrink the no-fly zones",
            )
        ws = cls(
            frame=frame,
            fence=fence,
            no_fly=no_fly,
            free=free,
            planning_free=planning_free,
            start=np.asarray(start, dtype=np.float64),
            goal=np.asarray(goal, dtype=np.float64),
            clearance_m=float(clearance_m),
            grid=build_edge_grid(_boundary_edges(planning_free), planning_free.bounds),
        )
        ws._check_endpoint("start", ws.start)
        ws._check_endpoint("goal", ws.goal)
        return ws

    def _check_endpoint(self, name: str, p: NDArray[np.float64]) -> None:
        if self.points_free(p[None])[0]:
            return
        pt = Point(p)
        for i, zone in enumerate(self.no_fly):
            if zone.distance(pt) <= self.clearance_m * _CHORD_FACTOR:
                inside = (
                    "inside"
                    if zone.covers(pt)
                    else f"within the {self.clearance_m:g} m clearance of"
                )
                raise MissionError(
                    name,
                    f"{name} ({p[0]:.1f}, {p[1]:.1f}) m is {inside} no-fly zone {i}",
                    f"move the {name} or that zone",
                )
        where = "outside the fence" if not self.fence.covers(pt) else "too close to the fence"
        raise MissionError(
            name,
            f"{name} ({p[0]:.1f}, {p[1]:.1f}) m is {where}",
            f"move the {name} inside the geofence, at least {self.clearance_m:g} m from its edge",
        )

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the planning free space, metres."""
        xmin, ymin, xmax, ymax = self.planning_free.bounds
        return float(xmin), float(ymin), float(xmax), float(ymax)

    def points_free(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether each of ``(N, 2)`` points (metres) is in the planning free space."""
        p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
        return points_free_many(self.grid, p)

    def segments_free(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.bool_]:
        """Whether each segment ``a[i] → b[i]`` (``(N, 2)`` metres) stays in the planning free space.

        Exact: the segment is tested against every boundary edge of :attr:`planning_free` near it;
        touching the boundary counts as not free.
        """
        pa = np.ascontiguousarray(a, dtype=np.float64).reshape(-1, 2)
        pb = np.ascontiguousarray(b, dtype=np.float64).reshape(-1, 2)
        return segments_free_many(self.grid, pa, pb)

    def path_violations(self, path: ArrayLike) -> list[int]:
        """Indices of the legs of ``path`` (``(N, 2)`` metres) that leave free space.

        Independent of the JIT-compiled queries: it asks shapely whether the free space covers
        each leg, so it can catch a bug in them.
        """
        p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        if len(p) == 1:
            return [] if self.free.covers(Point(p[0])) else [0]
        legs = [LineString(p[i : i + 2]) for i in range(len(p) - 1)]
        covered = shapely.covers(self.free, legs)
        return [i for i, ok in enumerate(covered) if not ok]

    def validate_path(self, path: ArrayLike) -> None:
        """Raise unless every leg of ``path`` (metres) lies in the free space.

        Raises
        ------
        PlanningError
            Naming the first leg that leaves free space; this is a bug and stops all output.
        """
        bad = self.path_violations(path)
        if bad:
            p = np.asarray(path).reshape(-1, 2)
            i = bad[0]
            raise PlanningError(
                f"safety check failed: leg {i} of {len(p) - 1} "
                f"({p[i][0]:.2f}, {p[i][1]:.2f}) → ({p[min(i + 1, len(p) - 1)][0]:.2f}, "
                f"{p[min(i + 1, len(p) - 1)][1]:.2f}) m leaves the free space; nothing was written"
            )


def _free_space(fence: BaseGeometry, no_fly: list[Polygon], clearance_m: float) -> BaseGeometry:
    obstacles = _offset(shapely.union_all(no_fly), clearance_m) if no_fly else Polygon()
    free = shapely.make_valid(_offset(fence, -clearance_m).difference(obstacles))
    return shapely.union_all(
        [g for g in getattr(free, "geoms", [free]) if isinstance(g, Polygon) and g.area > 0]
    )


def _local_circle(frame: LocalFrame, c: GeoCircle, *, outside: bool) -> Polygon:
    return _circle(frame.point_to_local(c.center), c.radius_m, outside=outside)


def _default_area(points: list[NDArray[np.float64]], zones: list[Polygon]) -> Polygon:
    """Without a fence: the bounding box of start, goal and zones with a 25 % (≥ 50 m) margin."""
    xmin, ymin, xmax, ymax = shapely.union_all([*zones, *(Point(p) for p in points)]).bounds
    margin = max(50.0, 0.25 * max(xmax - xmin, ymax - ymin))
    return shapely.box(xmin - margin, ymin - margin, xmax + margin, ymax + margin)
