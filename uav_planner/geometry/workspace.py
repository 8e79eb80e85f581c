"""The environment of a mission in local metres: fence, no-fly zones and clearance.

It answers exact vectorised queries for the planners and holds one independent route checker.

A :class:`Workspace` holds no start and no goal (as OMPL keeps ``SpaceInformation`` apart from
``ProblemDefinition``): it is built once and answers any number of :class:`Query` objects, and
:meth:`Workspace.add_zone` / :meth:`Workspace.remove_zone` update it incrementally (see
:mod:`.freespace`).

Free space = the fence (union of inclusion polygons and circles) shrunk by the clearance, minus
every no-fly zone grown by the clearance. Curved offsets are polygons whose chords lie outside the
true offset curve, so the clearance is kept everywhere, not only at the vertices.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any, TypeVar

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

from ..errors import MissionError, PlanningError
from ..mission import GeoCircle, GeoZone, Mission, Ring
from .frames import FRAME_RANGE_M, LOCAL_MAP_ORIGIN, MAX_DISTANCE_M, LocalFrame
from .freespace import CHORD_FACTOR, ClearedSpace, circle, offset, polygons
from .kernels import EdgeGrid, points_free_many, segments_free_many
from .zones import Zone, circle_radius, default_area, mission_points, zone_polygons

PLANNING_MARGIN_M = 0.05
"""Planners keep this much more than the clearance, metres, so that a path that grazes a zone
still passes the final check after its coordinates are rounded to the 1e-7° of MISSION_ITEM_INT
(about 1 cm)."""

T = TypeVar("T")


class RouteError(PlanningError):
    """A route leaves the free space.

    Attributes
    ----------
    leg
        Index of the first leg that leaves it.
    legs
        Number of legs.
    """

    def __init__(self, message: str, leg: int, legs: int) -> None:
        self.leg = leg
        self.legs = legs
        super().__init__(message)


@dataclass(frozen=True)
class Query:
    """A start and a goal on a workspace (OMPL's ``ProblemDefinition``), local metres.

    Attributes
    ----------
    start, goal
        ``(2,)`` positions ``(east, north)``, metres.
    """

    start: NDArray[np.float64]
    goal: NDArray[np.float64]

    @property
    def straight_m(self) -> float:
        """Straight-line distance from start to goal, metres."""
        return float(np.hypot(*(self.goal - self.start)))


@dataclass(frozen=True)
class WorkspaceSummary:
    """Facts about a workspace, and about a query on it when one is given.

    Attributes
    ----------
    fence_area_m2
        Area of the fence before clearance, m².
    no_fly_zones
        Number of no-fly zones.
    free_fraction
        Free area (after clearance) over fence area.
    clearance_m
        The clearance, metres.
    straight_line_m
        Start to goal, metres (``None`` without a query).
    start_sees_goal
        Whether the straight segment from start to goal is free (``None`` without a query).
    """

    fence_area_m2: float
    no_fly_zones: int
    free_fraction: float
    clearance_m: float
    straight_line_m: float | None = None
    start_sees_goal: bool | None = None

    def to_dict(self) -> dict[str, Any]:
        """The summary as JSON-ready values (areas to 0.1 m², fractions to 1e-4, lengths to cm)."""
        out: dict[str, Any] = {
            "fence_area_m2": round(self.fence_area_m2, 1),
            "no_fly_zones": self.no_fly_zones,
            "free_fraction": round(self.free_fraction, 4),
            "clearance_m": self.clearance_m,
        }
        if self.straight_line_m is not None:
            out["straight_line_m"] = round(self.straight_line_m, 2)
            out["start_sees_goal"] = self.start_sees_goal
        return out


class Workspace:
    """The environment: fence, no-fly zones and clearance in local ENU metres.

    Build it with :meth:`from_mission` or :meth:`from_local`, then ask :meth:`query` for a start
    and goal. Zones are keyed by id: a mission's zones get ``0 … n−1`` in mission order (polygons,
    then circles), and :meth:`add_zone` hands out the next ids.

    Attributes
    ----------
    frame
        The local frame (origin, WGS84 ⇄ metres).
    fence
        The flyable area before clearance (union of inclusion polygons and circles).
    clearance_m
        The clearance kept from every zone and from the fence's edge, metres.
    geographic
        Whether the user gave positions in latitude/longitude (errors then name them so).
    source
        The mission it was built from, if any.
    """

    def __init__(
        self,
        frame: LocalFrame,
        fence: BaseGeometry,
        zones: Sequence[Zone],
        clearance_m: float,
        *,
        geographic: bool,
        source: Mission | None = None,
        geo_zones: Sequence[GeoZone] | None = None,
    ) -> None:
        if not (math.isfinite(clearance_m) and 0 <= clearance_m <= MAX_DISTANCE_M):
            raise MissionError(
                "clearance", f"must be a finite number of metres in [0, 1000 km], got {clearance_m}"
            )
        self.frame = frame
        self.fence = fence
        self.clearance_m = float(clearance_m)
        self.geographic = geographic
        self.source = source
        shapes = zone_polygons(zones, frame)
        self._zones: dict[int, Polygon] = dict(enumerate(shapes))
        # For to_mission(): the mission's own WGS84 zones where it has them; local zones are
        # kept as given and converted, all at once, only when a mission is asked for.
        self._geo: dict[int, GeoZone] = dict(enumerate(geo_zones or ()))
        self._local: dict[int, Zone] = {} if geo_zones is not None else dict(enumerate(zones))
        self._next_id = len(shapes)
        no_room = MissionError(
            "fence",
            f"no free space is left inside the fence with clearance {clearance_m:g} m",
            "lower the clearance or shrink the no-fly zones",
        )
        # Before growing every zone: a clearance wider than the fence leaves nothing anyway.
        if polygons(offset(fence, -(self.clearance_m + PLANNING_MARGIN_M))).is_empty:
            raise no_room
        self._free = ClearedSpace(fence, self._zones, self.clearance_m, indexed=False)
        self._plan = ClearedSpace(
            fence, self._zones, self.clearance_m + PLANNING_MARGIN_M, indexed=True
        )
        if self._plan.effective.is_empty or self._plan.area <= 0:
            raise no_room
        self._cache: dict[str, Any] = {}
        self.version = 0

    # --- construction -----------------------------------------------------------------------

    @classmethod
    def from_mission(cls, mission: Mission) -> Workspace:
        """Project a mission's fence and zones to local metres around its origin.

        Raises
        ------
        MissionError
            No area to fly in, or none left after the clearance.
        """
        frame = LocalFrame(*mission.frame_origin)
        fence_parts: list[BaseGeometry] = [
            Polygon(frame.to_local(np.asarray(ring))) for ring in mission.fence
        ]
        fence_parts += [
            circle(
                frame.point_to_local(c.center),
                circle_radius("fence circle", c.radius_m),
                outside=False,
                north_rad=float(frame.north_rad(np.asarray(c.center, dtype=np.float64))),
            )
            for c in mission.fence_circles
        ]
        # All rings in one conversion (the same numbers as ring by ring, far fewer calls).
        rings = [np.asarray(ring) for ring in mission.no_fly]
        flat = frame.to_local(np.concatenate(rings)) if rings else np.zeros((0, 2))
        which = np.repeat(np.arange(len(rings)), [len(r) for r in rings])
        zones: list[Zone] = list(shapely.polygons(shapely.linearrings(flat, indices=which)))
        zones += [(frame.point_to_local(c.center), c.radius_m) for c in mission.no_fly_circles]
        if fence_parts:
            fence = shapely.union_all(fence_parts)
        elif zones:
            fence, _ = default_area(mission_points(mission, frame), zone_polygons(zones, frame))
        else:
            raise MissionError(
                "fence",
                "no geofence and no no-fly zones, so nothing bounds the area",
                "add an inclusion geofence polygon",
            )
        return cls(
            frame,
            fence,
            zones,
            mission.clearance_m,
            geographic=not mission.local_frame,
            source=mission,
            geo_zones=[*mission.no_fly, *mission.no_fly_circles],
        )

    @classmethod
    def from_local(
        cls,
        fence: BaseGeometry,
        zones: Iterable[Zone] = (),
        *,
        clearance_m: float = 0.0,
        frame: LocalFrame | None = None,
    ) -> Workspace:
        """Build a workspace from geometry in local metres.

        Parameters
        ----------
        fence
            The flyable area (a shapely polygon or multipolygon), metres.
        zones
            No-fly zones: shapely polygons or circles ``((east, north), radius)``, metres.
        clearance_m
            Distance kept from every zone and from the fence's edge, metres.
        frame
            The local frame the metres are in (default: the nominal origin of local maps).

        Raises
        ------
        MissionError
            No free space is left after the clearance.
        """
        return cls(
            frame or LocalFrame(*LOCAL_MAP_ORIGIN),
            fence,
            list(zones),
            clearance_m,
            geographic=False,
        )

    # --- zones ------------------------------------------------------------------------------

    @property
    def zones(self) -> dict[int, Polygon]:
        """Each no-fly zone by id, before clearance, metres."""
        return dict(self._zones)

    @property
    def no_fly(self) -> list[Polygon]:
        """The no-fly zones before clearance in id order, metres."""
        return [self._zones[i] for i in sorted(self._zones)]

    def add_zone(self, zone: Zone) -> int:
        """Add a no-fly zone (local metres); only the geometry it touches is rebuilt.

        Parameters
        ----------
        zone
            A shapely polygon, or a circle ``((east, north), radius)`` in metres.

        Returns
        -------
        int
            The new zone's id, for :meth:`remove_zone`.

        Raises
        ------
        MissionError
            The zone is not a valid polygon or circle, or it leaves no free space.
        """
        (shape,) = zone_polygons([zone], self.frame)
        zid = self._next_id
        self._next_id += 1
        self._free.add(zid, shape)
        self._plan.add(zid, shape)
        self._zones[zid] = shape
        self._local[zid] = zone
        self._changed()
        if self._plan.area <= 0:
            self.remove_zone(zid)
            raise MissionError(f"zone {zid}", "it leaves no free space", "make the zone smaller")
        return zid

    def remove_zone(self, zone_id: int) -> None:
        """Remove no-fly zone ``zone_id``; only the geometry it touched is rebuilt.

        Raises
        ------
        MissionError
            No zone has that id.
        """
        if zone_id not in self._zones:
            known = ", ".join(map(str, sorted(self._zones))) or "none"
            raise MissionError(f"zone {zone_id}", "no such zone", f"known ids: {known}")
        self._free.remove(zone_id)
        self._plan.remove(zone_id)
        del self._zones[zone_id]
        self._geo.pop(zone_id, None)
        self._local.pop(zone_id, None)
        self._changed()

    def _changed(self) -> None:
        self.version += 1
        self._cache.clear()

    def _geo_zones(self) -> list[GeoZone]:
        """Every zone in WGS84, in id order; the local ones converted in one call."""
        ids = sorted(self._local)
        parts = [
            np.asarray(z.exterior.coords)[:-1] if isinstance(z, Polygon) else np.asarray([z[0]])
            for z in (self._local[i] for i in ids)
        ]
        flat = self.frame.to_geo(np.concatenate(parts)) if parts else np.zeros((0, 2))
        out = dict(self._geo)
        at = 0
        for i, part in zip(ids, parts, strict=True):
            ll = [(float(a), float(b)) for a, b in flat[at : at + len(part)]]
            at += len(part)
            z = self._local[i]
            out[i] = tuple(ll) if isinstance(z, Polygon) else GeoCircle(ll[0], float(z[1]))
        return [out[i] for i in sorted(out)]

    # --- derived geometry -------------------------------------------------------------------

    def cached(self, key: str, make: Callable[[], T]) -> T:
        """``make()``, computed once per version of the zones (for derived data such as rasters)."""
        if key not in self._cache:
            self._cache[key] = make()
        value: T = self._cache[key]
        return value

    def is_cached(self, key: str) -> bool:
        """Whether :meth:`cached` holds ``key`` for this version of the zones."""
        return key in self._cache

    @property
    def free(self) -> BaseGeometry:
        """The free space (fence shrunk by the clearance minus the zones grown by it)."""
        return self.cached("free", self._free.shape)

    @property
    def planning_free(self) -> BaseGeometry:
        """:attr:`free` shrunk by :data:`PLANNING_MARGIN_M`: what the planners' queries see."""
        return self.cached("planning_free", self._plan.shape)

    @property
    def free_area(self) -> float:
        """Area of :attr:`free`, m²."""
        return self._free.area

    @property
    def planning_area(self) -> float:
        """Area of :attr:`planning_free`, m²."""
        return self._plan.area

    @property
    def grid(self) -> EdgeGrid:
        """The edge grid behind the JIT-compiled queries (boundary of :attr:`planning_free`)."""
        index = self._plan.index
        assert index is not None
        return index.grid

    def planning_edges(self) -> NDArray[np.float64]:
        """``(E, 4)`` every boundary edge of :attr:`planning_free`, metres."""
        index = self._plan.index
        assert index is not None
        return self.cached("edges", index.live_edges)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the planning free space, metres."""
        xmin, ymin, xmax, ymax = self._plan.effective.bounds
        return float(xmin), float(ymin), float(xmax), float(ymax)

    # --- queries ----------------------------------------------------------------------------

    def points_free(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether each of ``(N, 2)`` points (metres) is in the planning free space.

        A point with a NaN or infinite coordinate is not (the kernel's crossing count cannot
        tell: found by ``benchmarks/fuzz_api.py``, a start at ``(12, inf)`` was free).
        """
        p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
        return points_free_many(self.grid, p) & np.isfinite(p).all(axis=1)

    def segments_free(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.bool_]:
        """Whether each segment ``a[i] → b[i]`` (``(N, 2)`` metres) stays in the planning free space.

        Exact: the segment is tested against every boundary edge of :attr:`planning_free` near it;
        touching the boundary counts as not free.
        """
        pa = np.ascontiguousarray(a, dtype=np.float64).reshape(-1, 2)
        pb = np.ascontiguousarray(b, dtype=np.float64).reshape(-1, 2)
        return segments_free_many(self.grid, pa, pb)

    def query(self, start: ArrayLike, goal: ArrayLike) -> Query:
        """A start and goal (local metres) checked against the planning free space.

        Raises
        ------
        MissionError
            The start or goal is inside a zone, within the clearance of one, outside the fence
            or too close to its edge; the point is named in the user's terms (latitude/longitude
            when the mission came in them).
        """
        q = Query(
            np.asarray(start, dtype=np.float64).reshape(2).copy(),
            np.asarray(goal, dtype=np.float64).reshape(2).copy(),
        )
        self.check_point("start", q.start)
        self.check_point("goal", q.goal)
        return q

    def mission_query(self, mission: Mission) -> Query:
        """The query from ``mission``'s home to its goal, projected to this workspace's frame.

        Raises
        ------
        MissionError
            As :meth:`query`.
        """
        return self.query(
            self.frame.point_to_local(mission.home), self.frame.point_to_local(mission.goal)
        )

    def check_point(self, name: str, p: ArrayLike, *, geographic: bool | None = None) -> None:
        """Raise unless ``p`` (metres) is in the planning free space; ``name`` says what it is.

        ``geographic`` names the point in latitude/longitude (True) or metres (False) whatever
        the mission came in (``None``: as it came), for a point the user gave otherwise.

        Raises
        ------
        MissionError
            Naming the zone it is in or near, or the fence.
        """
        xy = np.asarray(p, dtype=np.float64).reshape(2)
        if self.points_free(xy[None])[0]:
            return
        if not np.isfinite(xy).all():
            raise MissionError(name, f"{name} ({xy[0]:g}, {xy[1]:g}) m is not a finite position")
        pt = Point(xy)
        reach = self.clearance_m * CHORD_FACTOR + PLANNING_MARGIN_M
        box = (xy[0] - reach, xy[1] - reach, xy[0] + reach, xy[1] + reach)
        for i in sorted(self._plan.zones_near(box)):
            zone = self._zones[i]
            if zone.distance(pt) <= reach:
                inside = (
                    "inside"
                    if zone.covers(pt)
                    else f"within the {self.clearance_m:g} m clearance of"
                )
                raise MissionError(
                    name,
                    f"{name} {self.describe(xy, geographic=geographic)} is {inside} no-fly zone {i}",
                    f"move the {name} or that zone",
                )
        where = "outside the fence" if not self.fence.covers(pt) else "too close to the fence"
        raise MissionError(
            name,
            f"{name} {self.describe(xy, geographic=geographic)} is {where}",
            f"move the {name} inside the geofence, at least {self.clearance_m:g} m from its edge",
        )

    def describe(self, p: ArrayLike, *, geographic: bool | None = None) -> str:
        """A point (metres) in the user's terms: ``(lat, lon)`` to 1e-7° or ``(x, y) m``.

        ``geographic`` overrides the terms the mission came in (``None``: those).
        """
        xy = np.asarray(p, dtype=np.float64).reshape(2)
        far = np.hypot(*xy) > FRAME_RANGE_M  # beyond what the frame converts: in metres
        if (self.geographic if geographic is None else geographic) and not far:
            lat, lon = self.frame.to_geo(xy[None])[0]
            return f"({lat:.7f}, {lon:.7f})"
        return f"({xy[0]:.2f}, {xy[1]:.2f}) m"

    # --- the route checker ------------------------------------------------------------------

    def path_violations(self, path: ArrayLike) -> list[int]:
        """Indices of the legs of ``path`` (``(N, 2)`` metres) that leave the free space.

        Independent of the JIT-compiled queries: shapely decides whether the effective fence
        covers each leg and whether the leg enters the interior of any zone component.
        """
        p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        if len(p) == 0:
            return []
        legs = (
            [Point(p[0])] if len(p) == 1 else [LineString(p[i : i + 2]) for i in range(len(p) - 1)]
        )
        fence = self.cached("fence_prepared", lambda: _prepared(self._free.effective))
        bad = set(np.flatnonzero(~shapely.covers(fence, legs)).tolist())
        tree, holes = self.cached("holes", self._hole_tree)
        if holes:
            leg_i, hole_i = tree.query(legs, predicate="intersects")
            if len(leg_i):
                # Interiors meet: DE-9IM "T********" (touching the boundary is allowed).
                inside = shapely.relate_pattern(
                    np.asarray(holes, dtype=object)[hole_i],
                    np.asarray(legs, dtype=object)[leg_i],
                    "T********",
                )
                bad |= set(leg_i[inside].tolist())
        return sorted(bad)

    def _hole_tree(self) -> tuple[shapely.STRtree, list[BaseGeometry]]:
        holes = self._free.inner()
        return shapely.STRtree(holes), holes

    def check_route(self, path: ArrayLike, *, consequence: str = "nothing was written") -> None:
        """Raise unless every leg of ``path`` (metres) lies in the free space.

        This is the one route checker: the final validator of a plan, the exports and the upload
        safety check all call it.

        Raises
        ------
        RouteError
            Naming the first leg that leaves the free space (points in the user's terms) and
            ending with ``consequence``.
        """
        bad = self.path_violations(path)
        if not bad:
            return
        p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        i = bad[0]
        legs = max(len(p) - 1, 1)
        a, b = p[i], p[min(i + 1, len(p) - 1)]
        raise RouteError(
            f"safety check failed: leg {i} of {legs} {self.describe(a)} → {self.describe(b)} "
            f"leaves the free space (clearance {self.clearance_m:g} m); {consequence}",
            i,
            legs,
        )

    # --- summaries and missions ------------------------------------------------------------

    def summary(self, query: Query | None = None) -> WorkspaceSummary:
        """Fence area, zones, free fraction and clearance (and the straight line of ``query``).

        With ``query``, also the straight line from start to goal and whether it is free.
        """
        area = float(self.fence.area)
        sees = None
        if query is not None:
            sees = not self.path_violations(np.stack([query.start, query.goal]))
        return WorkspaceSummary(
            fence_area_m2=area,
            no_fly_zones=len(self._zones),
            free_fraction=self.free_area / area if area > 0 else 0.0,
            clearance_m=self.clearance_m,
            straight_line_m=query.straight_m if query is not None else None,
            start_sees_goal=sees,
        )

    def to_mission(
        self, query: Query, *, altitude_m: float | None = None, name: str | None = None
    ) -> Mission:
        """The mission that flies ``query`` in this environment (WGS84), zones as they are now.

        Built on :attr:`source` when there is one (its altitude, rally points, home altitude and
        name are kept); zones added since keep their shape, circles as circles.
        """
        home, goal = (
            (float(a), float(b)) for a, b in self.frame.to_geo(np.stack([query.start, query.goal]))
        )
        geo = self._geo_zones()
        rings = tuple(z for z in geo if not isinstance(z, GeoCircle))
        circles = tuple(z for z in geo if isinstance(z, GeoCircle))
        base = self.source
        if base is None:
            base = Mission(
                name="workspace",
                home=home,
                goal=goal,
                clearance_m=self.clearance_m,
                fence=tuple(self._fence_rings()),
                origin=(self.frame.lat0, self.frame.lon0, self.frame.h0),
                local_frame=not self.geographic,
            )
        return replace(
            base,
            name=name or base.name,
            home=home,
            goal=goal,
            altitude_m=base.altitude_m if altitude_m is None else float(altitude_m),
            no_fly=rings,
            no_fly_circles=circles,
        )

    def _fence_rings(self) -> list[Ring]:
        out: list[Ring] = []
        for poly in getattr(self.fence, "geoms", [self.fence]):
            ll = self.frame.to_geo(np.asarray(poly.exterior.coords)[:-1])
            out.append(tuple((float(a), float(b)) for a, b in ll))
        return out


def _prepared(geom: BaseGeometry) -> BaseGeometry:
    shapely.prepare(geom)
    return geom
