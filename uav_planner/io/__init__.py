"""Mission readers and writers, and the UAS zone reader.

QGroundControl ``.plan``, GeoJSON, local-frame maps and QGC WPL 110; ED-318 and ED-269 zone files.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from ..errors import MissionError, MissionFileError
from ..geometry.workspace import Workspace
from ..mission import LatLon, Mission, MissionItem
from ..vocabulary import MissionType
from . import checks
from .geojson import is_geojson, parse_geojson, write_geojson
from .localmap import is_local_map, local_map_doc, parse_local_map, write_local_map
from .qgc_mission import is_qgc_mission
from .qgc_plan import EXTENSION_KEY, is_plan, not_a_plan, parse_plan, read_plan_items, write_plan
from .zones import load_zones


def load_mission(
    path: str | Path,
    *,
    goal: LatLon | None = None,
    clearance_m: float | None = None,
    altitude_m: float | None = None,
    check: bool = True,
) -> Mission:
    """Read a mission file, of any format, and check it.

    The package's one public file reader for missions (``load_*`` reads files in the public
    API; ``read_*`` are the per-format readers below it). :func:`load_checked` also returns the
    workspace the check built, to plan in.

    The format is told by the content, not the file name: a JSON object with ``"fileType":
    "Plan"`` is a QGroundControl plan, one with ``"type": "FeatureCollection"`` is GeoJSON, one
    with ``"frame": "local"`` is a local map.

    Parameters
    ----------
    path
        A QGroundControl ``.plan``, a GeoJSON FeatureCollection (``.geojson``/``.json``) or a
        local-frame map (``.json`` with ``"frame": "local"``).
    goal
        ``(lat, lon)`` degrees overriding the file's goal (the file then needs none).
    clearance_m
        Clearance from no-fly zones and the fence, metres, overriding the file's.
    altitude_m
        Flight altitude above home, metres, overriding the file's.
    check
        Whether the start and goal are checked to lie in the free space. False reads the file
        as it is (:func:`read_mission`): a whole mission (its
        :attr:`~uav_planner.mission.Mission.entries`) is checked leg by leg when it is routed
        (:func:`~uav_planner.planning.missions.route_mission`).

    Returns
    -------
    Mission
        The mission; with ``check``, its start and goal are known to lie in free space.

    Raises
    ------
    MissionFileError
        The file is missing, empty, malformed, of no known format, or describes an unusable
        mission; the one-line message names the file, the field and what is wrong.
    """
    if not check:
        return read_mission(path, goal=goal, clearance_m=clearance_m, altitude_m=altitude_m)
    return load_checked(path, goal=goal, clearance_m=clearance_m, altitude_m=altitude_m)[0]


def load_checked(
    path: str | Path,
    *,
    goal: LatLon | None = None,
    clearance_m: float | None = None,
    altitude_m: float | None = None,
) -> tuple[Mission, Workspace]:
    """:func:`load_mission`, with the mission's workspace that its check built (local metres).

    Planning in it (``Planner.plan(mission, workspace=ws)``) saves building it again: 0.3-0.5 s
    on a city of 4 km.

    Raises
    ------
    MissionFileError
        As :func:`load_mission`.
    """
    path = Path(path)
    mission = read_mission(path, goal=goal, clearance_m=clearance_m, altitude_m=altitude_m)
    return mission, check_start_goal(path, mission, goal_given=goal is not None)


def read_mission(
    path: str | Path,
    *,
    goal: LatLon | None = None,
    clearance_m: float | None = None,
    altitude_m: float | None = None,
    start_goal: bool = True,
) -> Mission:
    """Read a mission file of any format, told by its content; the user's items are kept.

    Unlike :func:`load_mission`, the mission is not checked against its zones here: a whole
    mission (:attr:`~uav_planner.mission.Mission.entries`) is checked leg by leg when it is
    routed (:func:`~uav_planner.planning.missions.route_mission`).

    Parameters
    ----------
    path
        A QGroundControl ``.plan``, a QGC WPL 110 ``.waypoints`` file (Mission Planner,
        MAVProxy), a GeoJSON FeatureCollection or a local map.
    goal
        ``(lat, lon)`` degrees: plan from home to this goal only (a start-and-goal mission).
    clearance_m
        Clearance from no-fly zones and the fence, metres, overriding the file's.
    altitude_m
        Flight altitude above home, metres, overriding the file's.
    start_goal
        Whether a ``.plan`` with this package's ``uavPlanner`` goal is a start-and-goal request
        (its items are then the route to plan again, not kept); False keeps its items, as an
        upload sends them.

    Raises
    ------
    MissionFileError
        The file is missing, empty, malformed, of no known format, or a fence or rally file
        rather than a mission; the one-line message names the file, the field and what is wrong.
    """
    path = Path(path)
    text = checks.read_text(path)
    if goal is not None:
        goal = checks.latlon(path, "--goal", goal[0], goal[1])
    if _looks_like_wpl(text):
        from .wpl_mission import read_wpl_mission

        mission = read_wpl_mission(path)
        if goal is not None:
            mission = replace(mission, goal=goal, entries=())
    elif text.lstrip().startswith(("{", "[")) or not text.strip():
        mission = _read_json_mission(path, goal, start_goal=start_goal)
    else:
        raise MissionFileError(path, "", f"not a mission file: {_text_kind(text)}; {FORMATS}")
    if clearance_m is not None:
        mission = replace(
            mission,
            clearance_m=checks.clearance(path, "--clearance", clearance_m),
            clearance_source="caller",
        )
    if altitude_m is not None:
        mission = replace(
            mission, altitude_m=checks.flight_altitude(path, "--altitude", altitude_m)
        )
    checks.span(path, mission)
    return mission


def read_item_file(path: str | Path) -> tuple[int, list[MissionItem]] | None:
    """A fence or rally file's items and their mission type; None for a mission file.

    Fence and rally files are QGC WPL 110 files of fence or rally items only (Mission Planner,
    MAVProxy's ``fence save``) and MAVProxy's point-list fence and ``RALLY`` files.

    Raises
    ------
    MissionFileError
        The file cannot be read, or is a malformed WPL file.
    """
    path = Path(path)
    text = checks.read_text(path)
    if _looks_like_wpl(text):
        from .wpl import read_wpl

        items = read_wpl(path)
        if items and items[0].mission_type != MissionType.MISSION:
            return int(items[0].mission_type), items
        return None
    from .mavproxy_files import is_point_fence, is_rally_list, read_point_fence, read_rally_list

    if is_point_fence(text):
        return int(MissionType.FENCE), read_point_fence(path)
    if is_rally_list(text):
        return int(MissionType.RALLY), read_rally_list(path)
    return None


def add_no_fly(mission: Mission, path: str | Path) -> Mission:
    """``mission`` with the zones of a ``--no-fly`` file added to its own.

    Exclusion zones join the mission's no-fly zones; inclusion zones (a fence) join its fence.

    Raises
    ------
    MissionFileError
        The file is of no zone format, or holds no zone (:func:`~.nofly.read_no_fly`).
    """
    from .nofly import read_no_fly

    path = Path(path)
    zones = read_no_fly(path, home=mission.home)
    mission = replace(
        mission,
        fence=mission.fence + zones.fence,
        no_fly=mission.no_fly + zones.no_fly,
        fence_circles=mission.fence_circles + zones.fence_circles,
        no_fly_circles=mission.no_fly_circles + zones.no_fly_circles,
    )
    checks.span(path, mission)
    return mission


def check_start_goal(path: Path, mission: Mission, *, goal_given: bool = False) -> Workspace:
    """The workspace of a start-and-goal ``mission``, its start and goal checked to be free.

    Raises
    ------
    MissionFileError
        The zones make no workspace, or the start or goal is not in its free space.
    """
    try:
        ws = Workspace.from_mission(mission)
        if goal_given:  # named as the user gave it: latitude/longitude, even on a local map
            ws.check_point("goal", ws.frame.point_to_local(mission.goal), geographic=True)
        ws.mission_query(mission)
    except MissionError as e:
        raise MissionFileError.wrap(path, e) from None
    checks.reach(path, mission)
    return ws


def _read_json_mission(path: Path, goal: LatLon | None, *, start_goal: bool) -> Mission:
    doc = checks.read_json(path)
    if is_plan(doc):
        mission = parse_plan(path, doc, goal=goal)
        ext = doc.get(EXTENSION_KEY)
        ours = isinstance(ext, dict) and ext.get("goal") is not None
        if goal is not None or (start_goal and ours):
            mission = replace(mission, entries=(), complex_items=())
        return mission
    if is_qgc_mission(doc):
        from .qgc_mission import parse_qgc_mission

        mission = parse_qgc_mission(path, doc)
        return mission if goal is None else replace(mission, goal=goal, entries=())
    if is_geojson(doc):
        return parse_geojson(path, doc, goal=goal)
    if is_local_map(doc):
        mission = parse_local_map(path, doc)
        return mission if goal is None else replace(mission, goal=goal)
    raise _unknown_format(path, doc)


FORMATS = (
    'mission files read: a QGC .plan (JSON with "fileType": "Plan") or .mission, a QGC WPL 110 '
    ".waypoints file (Mission Planner, MAVProxy), a GeoJSON FeatureCollection or a local map "
    '(JSON with "frame": "local")'
)
"""The formats a mission is read from, as the error for any other file says."""


def _text_kind(text: str) -> str:
    """What a text file that is no mission looks like, for the error."""
    from .mavproxy_files import is_point_fence, is_rally_list

    if is_rally_list(text):
        return "this looks like a MAVProxy rally file (RALLY rows), not a mission"
    if is_point_fence(text):
        return (
            "this looks like a MAVProxy fence point list (lat lon rows), not a mission: "
            "give it with --no-fly"
        )
    return "not JSON and not QGC WPL text"


def _looks_like_wpl(text: str) -> bool:
    """Whether ``text`` is a QGC WPL file: its first line that is no ``#`` comment says so."""
    for line in text.splitlines():
        stripped = line.strip()
        if stripped and not stripped.startswith("#"):
            return stripped.startswith("QGC WPL")
    return False


_GEOJSON_TYPES = frozenset(
    {"Feature", "Point", "MultiPoint", "LineString", "MultiLineString", "Polygon", "MultiPolygon",
     "GeometryCollection"}
)  # fmt: skip


def _unknown_format(path: Path, doc: Any) -> MissionFileError:
    if path.suffix.lower() == ".plan":
        return not_a_plan(path, doc)
    if isinstance(doc, dict) and isinstance(doc.get("type"), str) and doc["type"] in _GEOJSON_TYPES:
        return MissionFileError(
            path,
            "type",
            f"is {checks.shown(doc['type'])}; a GeoJSON mission is a FeatureCollection of its features",
        )
    return MissionFileError(
        path, "", f"not a mission file: JSON of no known mission format; {FORMATS}"
    )


__all__ = [
    "add_no_fly",
    "check_start_goal",
    "is_geojson",
    "is_local_map",
    "is_plan",
    "load_checked",
    "load_mission",
    "load_zones",
    "local_map_doc",
    "parse_geojson",
    "parse_local_map",
    "parse_plan",
    "read_item_file",
    "read_mission",
    "read_plan_items",
    "write_geojson",
    "write_local_map",
    "write_plan",
]
