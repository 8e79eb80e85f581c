"""The area of ``uav-planner survey``: a GeoJSON polygon, or a ``.plan``'s survey or geofence.

:func:`read_survey_area` tells the format by the content, as :func:`~uav_planner.io.read_mission`
does:

- **GeoJSON**: a Polygon or MultiPolygon geometry, a Feature of one, or a FeatureCollection whose
  polygons without a role (or with role ``"survey"``) are the area, beside ``"no-fly"`` and
  ``"fence"`` zones and a ``"start"`` Point as in a mission file
  (:func:`~.geojson.survey_geojson`). Home is ``home``, else the start, else the area's first
  vertex.
- **QGroundControl .plan**: the polygon of its survey complex item (one survey; a plan with
  several is refused: ``uav-planner plan`` replans each); without one, its geofence inclusion
  polygon (one), which then also bounds the flight. The plan's geofence and no-fly zones, home
  (``plannedHomePosition``, unless ``home``), firmware type and clearance come along; its mission
  items do not (the survey command writes a new mission).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

from ..errors import MissionFileError
from ..mission import DEFAULT_CLEARANCE_M, LatLon, Mission, MissionInfo
from . import checks, read_mission
from .geojson import AreaPolygon, survey_geojson


@dataclass(frozen=True)
class SurveyArea:
    """A survey area and the mission around it.

    Attributes
    ----------
    mission
        Home, the fence and no-fly zones, the clearance and the file's firmware and vehicle
        type; no entries.
    polygons
        The area, ``(exterior, holes)`` of ``(lat, lon)`` rings.
    source
        Where the area came from, for messages (``"the survey at mission.items[2]"``).
    """

    mission: Mission
    polygons: tuple[AreaPolygon, ...]
    source: str


def read_survey_area(
    path: str | Path, *, clearance_m: float | None = None, home: LatLon | None = None
) -> SurveyArea:
    """Read a survey area file (module text).

    Parameters
    ----------
    path
        A GeoJSON file or a QGroundControl ``.plan``.
    clearance_m
        Clearance from the zones and the fence, metres, overriding the file's.
    home
        Home and take-off ``(lat, lon)``, overriding the file's.

    Raises
    ------
    MissionFileError
        The file is unreadable, of another format, or holds no usable area; the line names it.
    """
    path = Path(path)
    doc = checks.read_json(path)
    if isinstance(doc, dict) and doc.get("fileType") == "Plan":
        area = _from_plan(path, clearance_m)
    else:
        area = _from_geojson(path, doc, clearance_m)
    if home is not None:
        lat, lon = checks.latlon(path, "--home", home[0], home[1])
        mission = replace(area.mission, home=(lat, lon), goal=(lat, lon), origin=(lat, lon, 0.0))
        area = replace(area, mission=mission)
    checks.span(path, replace(area.mission, fence=area.mission.fence + _outers(area.polygons)))
    return area


def _outers(polygons: tuple[AreaPolygon, ...]) -> tuple[tuple[LatLon, ...], ...]:
    return tuple(outer for outer, _ in polygons)


def _from_plan(path: Path, clearance_m: float | None) -> SurveyArea:
    mission = read_mission(path, clearance_m=clearance_m, start_goal=False)
    surveys = [c for c in mission.complex_items if c.kind == "survey"]
    if len(surveys) > 1:
        raise MissionFileError(
            path,
            "mission.items",
            f"holds {len(surveys)} surveys ({', '.join(c.label for c in surveys)}); the survey "
            "command plans one area",
            "give a plan with one survey, or replan them all around the zones with "
            "`uav-planner plan`",
        )
    if surveys:
        where = f"{surveys[0].label}.polygon"
        corners = json.loads(surveys[0].raw).get("polygon")
        pts = [
            checks.latlon(path, f"{where}[{k}]", *_pair(path, f"{where}[{k}]", p))
            for k, p in enumerate(checks.array(path, where, corners))
        ]
        polygons: tuple[AreaPolygon, ...] = ((checks.ring(path, where, pts), ()),)
        source = f"the survey at {surveys[0].label}"
    elif len(mission.fence) == 1:
        polygons = ((mission.fence[0], ()),)
        source = "the geofence inclusion polygon"
    else:
        what = (
            f"has {len(mission.fence)} geofence inclusion polygons and no survey"
            if mission.fence
            else "has no survey and no geofence inclusion polygon"
        )
        raise MissionFileError(
            path,
            "mission",
            f"{what}: nothing says which area to survey",
            "draw a survey (or one inclusion fence) in QGroundControl, or give the area as a "
            "GeoJSON polygon",
        )
    info = replace(mission.info, doc=None, notes=())
    return SurveyArea(replace(mission, entries=(), complex_items=(), info=info), polygons, source)


def _pair(path: Path, where: str, value: object) -> tuple[object, object]:
    if not isinstance(value, list) or len(value) < 2:
        raise MissionFileError(path, where, f"expected [lat, lon], got {checks.shown(value)}")
    return value[0], value[1]


def _from_geojson(path: Path, doc: object, clearance_m: float | None) -> SurveyArea:
    found = survey_geojson(path, doc)
    props = found.properties
    home = found.start or found.areas[0][0][0]
    given = props.get("clearance_m")
    if clearance_m is not None:
        clearance, source = checks.clearance(path, "--clearance", clearance_m), "caller"
    elif given is not None:
        clearance, source = checks.clearance(path, "properties.clearance_m", given), "file"
    else:
        clearance, source = DEFAULT_CLEARANCE_M, "default"
    mission = Mission(
        name=checks.name(path, "properties.name", props.get("name", path.stem[:256])),
        home=home,
        goal=home,
        clearance_m=clearance,
        clearance_source=source,
        fence=found.fence,
        no_fly=found.no_fly,
        fence_circles=found.fence_circles,
        no_fly_circles=found.no_fly_circles,
        origin=(home[0], home[1], 0.0),
        info=MissionInfo(format="geojson"),
    )
    return SurveyArea(mission, found.areas, "the GeoJSON polygon")
