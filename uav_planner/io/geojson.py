"""GeoJSON missions and routes (RFC 7946: WGS84, positions in ``[lon, lat(, alt)]`` order).

A mission is a ``FeatureCollection`` whose features carry a ``"role"`` property:

- ``"fence"``: a Polygon or MultiPolygon, the flyable area (several are united). A hole in a fence
  polygon is a no-fly zone.
- ``"no-fly"``: a Polygon or MultiPolygon to avoid. A hole in it is filled (the whole outline is
  avoided, which is safe) with a warning.
- ``"fence"`` or ``"no-fly"`` on a Point with a ``"radius_m"`` property: a circle.
- ``"start"`` and ``"goal"``: one Point each.
- ``"rally"``: a Point, optional ``"alt_m"`` (metres above home).

The collection's ``properties`` may give ``name``, ``altitude_m`` (above home, default 30) and
``clearance_m`` (default :data:`~uav_planner.mission.DEFAULT_CLEARANCE_M`, 5 m). Other features (e.g. the ``"route"`` LineString that
:func:`write_geojson` adds) are ignored by the reader. A polygon without a role is an error, as it
might be a no-fly zone.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from numpy.typing import ArrayLike
from shapely.geometry import Polygon

from ..errors import MissionFileError
from ..geometry.workspace import Workspace
from ..mission import (
    DEFAULT_ALTITUDE_M,
    DEFAULT_CLEARANCE_M,
    GeoCircle,
    LatLon,
    Mission,
    MissionInfo,
    Ring,
)
from . import checks
from .atomic import write_text

log = logging.getLogger(__name__)

_ROLES = ("fence", "no-fly", "start", "goal", "rally")


def is_geojson(doc: Any) -> bool:
    """Whether a parsed JSON document is a GeoJSON FeatureCollection."""
    return isinstance(doc, dict) and doc.get("type") == "FeatureCollection"


def parse_geojson(path: Path, doc: dict[str, Any], *, goal: LatLon | None = None) -> Mission:
    """Turn a parsed GeoJSON FeatureCollection into a :class:`Mission`.

    Parameters
    ----------
    path
        The file (for error messages and the default name).
    doc
        The parsed JSON; :func:`is_geojson` is true for it.
    goal
        ``(lat, lon)`` degrees overriding the file's goal (then the file needs none).

    Returns
    -------
    Mission
        Origin at the start (``(lat, lon, 0)``).

    Raises
    ------
    MissionFileError
        A feature or field is missing or malformed; the message names it.
    """
    props, parts = _read(path, doc)
    start, goal = _start_goal(path, parts.points, goal)
    return Mission(
        name=checks.name(path, "properties.name", props.get("name", path.stem[:256])),
        home=start,
        goal=goal,
        altitude_m=checks.flight_altitude(
            path, "properties.altitude_m", props.get("altitude_m", DEFAULT_ALTITUDE_M)
        ),
        clearance_m=checks.clearance(
            path, "properties.clearance_m", props.get("clearance_m", DEFAULT_CLEARANCE_M)
        ),
        clearance_source="file" if props.get("clearance_m") is not None else "default",
        info=MissionInfo(format="geojson"),
        fence=tuple(parts.fence),
        no_fly=tuple(parts.no_fly),
        fence_circles=tuple(parts.circles["fence"]),
        no_fly_circles=tuple(parts.circles["no-fly"]),
        origin=(start[0], start[1], 0.0),
        rally=tuple(parts.rally),
    )


def geojson_zones(
    path: Path, doc: dict[str, Any]
) -> tuple[tuple[Ring, ...], tuple[Ring, ...], tuple[GeoCircle, ...], tuple[GeoCircle, ...]]:
    """The zones of a parsed GeoJSON FeatureCollection, read as :func:`parse_geojson` reads them.

    Returns
    -------
    tuple
        Inclusion polygons (``"fence"``), exclusion polygons (``"no-fly"``, and a fence
        polygon's holes), inclusion circles and exclusion circles. Start, goal and rally
        points are read (and checked) but not returned; the file needs none of them.

    Raises
    ------
    MissionFileError
        As :func:`parse_geojson`, but for a missing start or goal.
    """
    _, parts = _read(path, doc)
    return (
        tuple(parts.fence),
        tuple(parts.no_fly),
        tuple(parts.circles["fence"]),
        tuple(parts.circles["no-fly"]),
    )


SURVEY_ROLE = "survey"
"""The role of a survey area's polygon in a FeatureCollection (a polygon without a role is one too
where a survey area is read: :func:`survey_geojson`)."""

AreaPolygon = tuple[Ring, tuple[Ring, ...]]
"""A polygon as ``(exterior ring, holes)``, each ring of ``(lat, lon)``."""


@dataclass(frozen=True)
class SurveyGeoJson:
    """What a GeoJSON survey area file holds (:func:`survey_geojson`).

    Attributes
    ----------
    areas
        The survey polygons.
    properties
        The collection's ``properties`` (``name``, ``clearance_m``); empty for a bare geometry.
    fence, no_fly, fence_circles, no_fly_circles
        The features with a ``"fence"`` or ``"no-fly"`` role, as :func:`parse_geojson` reads them.
    start
        The ``"start"`` Point, ``None`` without one.
    """

    areas: tuple[AreaPolygon, ...]
    properties: dict[str, Any]
    fence: tuple[Ring, ...] = ()
    no_fly: tuple[Ring, ...] = ()
    fence_circles: tuple[GeoCircle, ...] = ()
    no_fly_circles: tuple[GeoCircle, ...] = ()
    start: LatLon | None = None


def survey_geojson(path: Path, doc: Any) -> SurveyGeoJson:
    """A survey area: a Polygon or MultiPolygon geometry, a Feature of one, or a collection.

    In a FeatureCollection the polygons without a role (or with role ``"survey"``) are the area;
    the other features are read by their role as in a mission file (``"no-fly"`` and ``"fence"``
    zones, a ``"start"`` Point). A hole in an area polygon is left out of the survey.

    Raises
    ------
    MissionFileError
        No area polygon, or a feature or polygon is malformed; the message names it.
    """
    budget = checks.Budget(path)
    if not isinstance(doc, dict):
        raise MissionFileError(path, "", "expected a GeoJSON object")
    kind = doc.get("type")
    if kind in ("Polygon", "MultiPolygon"):
        return SurveyGeoJson(_area_polygons(path, "", doc, budget), {})
    if kind == "Feature":
        geom = doc.get("geometry")
        if not isinstance(geom, dict) or geom.get("type") not in ("Polygon", "MultiPolygon"):
            raise MissionFileError(path, "geometry", "a survey area is a Polygon or MultiPolygon")
        return SurveyGeoJson(_area_polygons(path, "geometry", geom, budget), {})
    if kind != "FeatureCollection":
        raise MissionFileError(
            path,
            "type",
            f"is {checks.shown(kind)}; a survey area is a GeoJSON Polygon, MultiPolygon, a "
            "Feature of one or a FeatureCollection",
        )
    areas: list[AreaPolygon] = []

    def area(where: str, feature: Any) -> bool:
        """Take ``feature`` into ``areas`` if it is a survey polygon."""
        fprops = feature.get("properties") if isinstance(feature, dict) else None
        geom = feature.get("geometry") if isinstance(feature, dict) else None
        role = fprops.get("role") if isinstance(fprops, dict) else None
        polygonal = isinstance(geom, dict) and geom.get("type") in ("Polygon", "MultiPolygon")
        if not (polygonal and role in (None, SURVEY_ROLE)):
            return False
        assert isinstance(geom, dict)
        areas.extend(_area_polygons(path, f"{where}.geometry", geom, budget))
        return True

    props, parts = _read(path, doc, budget, take=area)
    if not areas:
        raise MissionFileError(
            path,
            "features",
            'no survey area: add a Polygon feature without a role (or with role "survey")',
        )
    return SurveyGeoJson(
        tuple(areas),
        props,
        tuple(parts.fence),
        tuple(parts.no_fly),
        tuple(parts.circles["fence"]),
        tuple(parts.circles["no-fly"]),
        parts.points.get("start"),
    )


def _area_polygons(
    path: Path, gwhere: str, geom: dict[str, Any], budget: checks.Budget
) -> tuple[AreaPolygon, ...]:
    """The polygons of a Polygon or MultiPolygon geometry (at ``gwhere``), holes kept."""
    where = f"{gwhere}.coordinates" if gwhere else "coordinates"
    if geom["type"] == "Polygon":
        outer, holes = _polygon(path, where, geom.get("coordinates"), budget)
        return ((outer, tuple(holes)),)
    out = []
    for k, rings in enumerate(checks.array(path, where, geom.get("coordinates"))):
        outer, holes = _polygon(path, f"{where}[{k}]", rings, budget)
        out.append((outer, tuple(holes)))
    return tuple(out)


def _read(
    path: Path,
    doc: dict[str, Any],
    budget: checks.Budget | None = None,
    *,
    take: Callable[[str, Any], bool] | None = None,
) -> tuple[dict[str, Any], _Parts]:
    """The collection's ``properties`` and what its features add up to.

    ``take(where, feature)`` may claim a feature first (a survey's area): one it returns
    ``True`` for is not read as a mission file's. ``budget`` is shared with the caller's reads.
    """
    features = doc.get("features")
    if not isinstance(features, list):
        raise MissionFileError(path, "features", "missing or not a list")
    props = doc.get("properties") or {}
    if not isinstance(props, dict):
        raise MissionFileError(path, "properties", "must be an object")
    parts = _Parts(budget or checks.Budget(path))
    for i, feature in enumerate(features):
        where = f"features[{i}]"
        if take is None or not take(where, feature):
            _read_feature(path, where, feature, parts)
    return props, parts


@dataclass
class _Parts:
    """What a mission file's features add up to, in file order (lat/lon degrees, metres)."""

    budget: checks.Budget
    fence: list[Ring] = field(default_factory=list)
    no_fly: list[Ring] = field(default_factory=list)
    circles: dict[str, list[GeoCircle]] = field(default_factory=lambda: {"fence": [], "no-fly": []})
    points: dict[str, LatLon] = field(default_factory=dict)
    rally: list[tuple[float, float, float]] = field(default_factory=list)


def _read_feature(path: Path, where: str, feature: Any, parts: _Parts) -> None:
    """Add one feature (``features[i]``, named ``where`` in errors) to ``parts`` by its role.

    Raises
    ------
    MissionFileError
        The feature is malformed, a polygon has no mission role, or a geometry cannot have its
        role.
    """
    if not isinstance(feature, dict) or feature.get("type") != "Feature":
        raise MissionFileError(path, where, 'expected an object with "type": "Feature"')
    fprops = feature.get("properties") or {}
    if not isinstance(fprops, dict):
        raise MissionFileError(path, f"{where}.properties", "must be an object")
    role = fprops.get("role")
    geom = feature.get("geometry")
    if not isinstance(geom, dict) or not isinstance(geom.get("type"), str):
        raise MissionFileError(path, f"{where}.geometry", "missing or without a type")
    kind = checks.printable(geom["type"])
    gwhere = f"{where}.geometry"
    if role not in _ROLES:
        if kind in ("Polygon", "MultiPolygon"):
            raise MissionFileError(
                path,
                f"{where}.properties.role",
                f'is {checks.shown(role)}; a polygon needs role "fence" or "no-fly"',
            )
        log.debug("%s: %s: ignoring a %s with role %r", path, where, kind, role)
        return
    if role in ("fence", "no-fly") and kind in ("Polygon", "MultiPolygon"):
        _read_polygons(path, gwhere, role, geom, parts)
    elif kind == "Point" and role in ("fence", "no-fly"):
        parts.circles[role].append(_circle(path, where, role, fprops, geom))
        parts.budget.zone(where)
    elif kind == "Point" and role in ("start", "goal"):
        if role in parts.points:
            raise MissionFileError(path, where, f"a second {role} Point; give exactly one")
        parts.points[role] = _position(path, gwhere, geom)
    elif kind == "Point" and role == "rally":
        if len(parts.rally) == checks.MAX_ITEMS:
            raise MissionFileError(
                path, where, f"more than {checks.MAX_ITEMS} rally points", "keep fewer"
            )
        lat, lon = _position(path, gwhere, geom)
        alt = checks.altitude(path, f"{where}.properties.alt_m", fprops.get("alt_m", 0.0))
        parts.rally.append((lat, lon, alt))
    else:
        raise MissionFileError(path, gwhere, f"a {kind} cannot have role {checks.shown(role)}")


def _read_polygons(path: Path, gwhere: str, role: str, geom: dict[str, Any], parts: _Parts) -> None:
    """Add a fence or no-fly Polygon or MultiPolygon geometry (at ``gwhere``) to ``parts``.

    A fence polygon's holes are no-fly zones; a no-fly polygon's holes are filled, with a
    warning (the whole outline is avoided, which is safe).
    """
    kind = geom["type"]
    polygons = [geom.get("coordinates")]
    if kind == "MultiPolygon":
        polygons = checks.array(path, f"{gwhere}.coordinates", geom.get("coordinates"))
    for k, rings in enumerate(polygons):
        pwhere = f"{gwhere}.coordinates" + (f"[{k}]" if kind == "MultiPolygon" else "")
        outer, holes = _polygon(path, pwhere, rings, parts.budget)
        if role == "fence":
            parts.fence.append(outer)
            parts.no_fly.extend(holes)
        else:
            parts.no_fly.append(outer)
            if holes:
                log.warning(
                    "%s: %s: the no-fly zone's %d hole(s) are treated as no-fly too",
                    path,
                    pwhere,
                    len(holes),
                )


def _circle(
    path: Path, where: str, role: str, fprops: dict[str, Any], geom: dict[str, Any]
) -> GeoCircle:
    """A fence or no-fly circle: the Point of feature ``where`` and its ``radius_m`` (> 0 m)."""
    if "radius_m" not in fprops:
        raise MissionFileError(
            path, f"{where}.properties.radius_m", f"a {role} Point needs a radius_m"
        )
    radius = checks.radius(path, f"{where}.properties.radius_m", fprops["radius_m"])
    return GeoCircle(_position(path, f"{where}.geometry", geom), radius)


def _start_goal(
    path: Path, points: dict[str, LatLon], goal: LatLon | None
) -> tuple[LatLon, LatLon]:
    """The file's start and its goal, or ``goal`` when given (then the file needs none)."""
    if "start" not in points:
        raise MissionFileError(
            path, "features", 'no start: add a Point feature with "role": "start"'
        )
    if goal is None:
        if "goal" not in points:
            raise MissionFileError(
                path, "features", 'no goal: add a Point feature with "role": "goal"'
            )
        goal = points["goal"]
    return points["start"], goal


def write_geojson(
    path: str | Path,
    mission: Mission,
    waypoints: ArrayLike,
    *,
    workspace: Workspace | None = None,
) -> None:
    """Write a planned route with its mission as a GeoJSON FeatureCollection.

    The file holds the route LineString (``"role": "route"``, ``[lon, lat, alt]``), the start and
    goal Points, the fence and no-fly polygons (exterior rings counter-clockwise, as RFC 7946
    asks) and circles, rally points, and the mission's name, altitude and clearance in the
    collection's properties, so it reads back as the same mission. Before anything is written,
    each leg of the route is checked, exactly, against the mission's free space.

    Parameters
    ----------
    path
        Output file; written atomically.
    mission
        The mission the route was planned for.
    waypoints
        ``(N, 3)`` ``[lat, lon, alt]``: degrees and metres above home, start to goal.
    workspace
        The mission's workspace, when one is built already (a plan result's): the legs are
        checked in it. ``None``: built here from ``mission``.

    Raises
    ------
    PlanningError
        A leg of the route leaves the free space; nothing is written.
    MissionError
        The mission itself is unusable.
    ValueError
        ``waypoints`` is not a finite ``(N, 3)`` array with N ≥ 1.
    """
    wp = np.asarray(waypoints, dtype=np.float64)
    if wp.ndim != 2 or wp.shape[1] != 3 or len(wp) == 0 or not np.isfinite(wp).all():
        raise ValueError(f"waypoints must be finite (N, 3) [lat, lon, alt], got shape {wp.shape}")
    ws = workspace or Workspace.from_mission(mission)
    ws.check_route(ws.frame.to_local(wp[:, :2]))

    def feature(geometry: dict[str, Any], **properties: Any) -> dict[str, Any]:
        return {"type": "Feature", "properties": properties, "geometry": geometry}

    def point(latlon: LatLon) -> dict[str, Any]:
        return {"type": "Point", "coordinates": [latlon[1], latlon[0]]}

    features = [
        feature(
            {
                "type": "LineString",
                "coordinates": [[lon, lat, alt] for lat, lon, alt in wp.tolist()],
            },
            role="route",
        ),
        feature(point(mission.home), role="start"),
        feature(point(mission.goal), role="goal"),
    ]
    for role, rings in (("fence", mission.fence), ("no-fly", mission.no_fly)):
        features += [feature(_polygon_geometry(ring), role=role) for ring in rings]
    for role, circles in (("fence", mission.fence_circles), ("no-fly", mission.no_fly_circles)):
        features += [feature(point(c.center), role=role, radius_m=c.radius_m) for c in circles]
    features += [
        feature(point((lat, lon)), role="rally", alt_m=alt) for lat, lon, alt in mission.rally
    ]
    doc = {
        "type": "FeatureCollection",
        "properties": {
            "name": mission.name,
            "altitude_m": mission.altitude_m,
            "clearance_m": mission.clearance_m,
        },
        "features": features,
    }
    write_text(Path(path), json.dumps(doc, indent=1, allow_nan=False) + "\n")


def _lonlat(path: Path, where: str, value: Any) -> LatLon:
    """A GeoJSON position ``[lon, lat(, alt)]`` as ``(lat, lon)``."""
    if not isinstance(value, list) or len(value) < 2:
        raise MissionFileError(
            path, where, f"expected a position [lon, lat], got {checks.shown(value)}"
        )
    return checks.latlon(path, where, value[1], value[0])


def _position(path: Path, where: str, geom: dict[str, Any]) -> LatLon:
    return _lonlat(path, f"{where}.coordinates", geom.get("coordinates"))


def _polygon(path: Path, where: str, rings: Any, budget: checks.Budget) -> tuple[Ring, list[Ring]]:
    """A GeoJSON polygon (exterior ring, then holes) as ``(exterior, holes)`` of lat/lon rings."""
    rings = checks.array(path, where, rings)
    if not rings:
        raise MissionFileError(path, where, "a polygon needs at least its exterior ring")
    out = []
    for r, ring in enumerate(rings):
        rwhere = f"{where}[{r}]"
        pts = [_lonlat(path, f"{rwhere}[{k}]", p) for k, p in enumerate(budget.ring(rwhere, ring))]
        out.append(checks.ring(path, rwhere, pts))
    outer, holes = out[0], out[1:]
    poly = Polygon(outer, holes)
    if holes and not poly.is_valid:
        raise MissionFileError(
            path, where, "its holes cross the exterior ring or each other", "fix the polygon"
        )
    return outer, holes


def _polygon_geometry(ring: Ring) -> dict[str, Any]:
    """A lat/lon ring as a closed, counter-clockwise GeoJSON Polygon."""
    lonlat = [(lon, lat) for lat, lon in ring]
    if not shapely.is_ccw(shapely.LinearRing(lonlat)):
        lonlat.reverse()
    return {"type": "Polygon", "coordinates": [[[x, y] for x, y in [*lonlat, lonlat[0]]]]}
