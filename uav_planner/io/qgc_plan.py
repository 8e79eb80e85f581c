"""QGroundControl ``.plan`` files (JSON): reader and writer.

The reader takes what QGroundControl writes: ``geoFence.polygons`` and ``geoFence.circles``
(``inclusion`` true = geofence, false = no-fly zone), ``mission.plannedHomePosition`` as the start
and home, the last mission item with a position as the goal, and ``rallyPoints``. It also reads the
optional top-level key ``"uavPlanner"`` that :func:`write_plan` adds (QGroundControl and MAVSDK
ignore keys they do not know)::

    "uavPlanner": {"version": 1, "name": str, "goal": [lat, lon], "altitude_m": m, "clearance_m": m,
                   "surveys": [{"first": i, "count": n, "check": str, "complexItem": {...}}]}

so that a file this package wrote reads back as the same mission (exact goal, altitude and
clearance). ``surveys`` (only when there are some) keeps each survey this package planned anew
around the zones and wrote as its ``count`` simple items from ``mission.items[first]``: the
original ``ComplexItem`` verbatim, and a digest of its items (:mod:`.qgc_items`). Read back, those
items are that survey's again (:attr:`~uav_planner.mission.Mission.complex_items`), so ``plan``
replans it from its own parameters; items edited since no longer match, and are read as plain
items with a note. QGroundControl drops the key when it saves the plan again. Every mission item is kept, in order, as an :class:`~uav_planner.mission.Entry`
(:mod:`.qgc_items` reads every item form QGroundControl loads, and the items of its surveys and
corridor scans); a file QGroundControl would refuse is refused with one line.

The writer follows QGroundControl's format (``fileType`` Plan, version 1; mission version 2 of
``SimpleItem`` entries; geoFence version 2 with polygon version 1; rallyPoints version 2), which is
also what MAVSDK's ``.plan`` importer requires. Mission items travel as MISSION_ITEM_INT content
(frames ``GLOBAL_INT`` 5, ``GLOBAL_RELATIVE_ALT_INT`` 6, ``GLOBAL_TERRAIN_ALT_INT`` 11); in the file
they carry the frame numbers QGroundControl writes (0, 3, 10), and the reader maps them back.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MissionError, MissionFileError, PlanningError
from ..geometry import safety
from ..geometry.workspace import Workspace
from ..items import fence_items, rally_items, wire_items
from ..mission import (
    DEFAULT_ALTITUDE_M,
    DEFAULT_CLEARANCE_M,
    DEFAULT_FLAVOUR,
    Flavour,
    GeoCircle,
    LatLon,
    Mission,
    MissionInfo,
    MissionItem,
    Ring,
)
from ..vocabulary import Command, Frame, MissionType
from . import checks
from .atomic import write_text
from .qgc_items import (
    PlanItems,
    load_json,
    read_items,
    restore_replanned,
    simple_item,
    write_items,
)

EXTENSION_KEY = "uavPlanner"
"""Top-level key of the uav-planner additions in a ``.plan`` file."""

SURVEYS_KEY = "surveys"
"""The key, in :data:`EXTENSION_KEY`, of the surveys written as the simple items planned here."""

_MAV_TYPE_QUADROTOR = 2


def is_plan(doc: Any) -> bool:
    """Whether a parsed JSON document is a QGroundControl plan (``fileType`` ``"Plan"``)."""
    return isinstance(doc, dict) and doc.get("fileType") == "Plan"


def parse_plan(path: Path, doc: dict[str, Any], *, goal: LatLon | None = None) -> Mission:
    """Turn a parsed ``.plan`` into a :class:`Mission` that holds every item of the file.

    Parameters
    ----------
    path
        The file (for error messages and the default name).
    doc
        The parsed JSON; :func:`is_plan` is true for it.
    goal
        ``(lat, lon)`` degrees overriding the file's goal.

    Returns
    -------
    Mission
        Origin at home (``(home lat, home lon, 0)``). :attr:`~Mission.entries` holds every
        mission item in file order (those of surveys and corridor scans in their group), DO_JUMP
        targets as entry indices; :attr:`~Mission.info` the firmware and vehicle type, speeds
        and the document (``json.dumps(doc)``, so that :func:`write_plan_mission` keeps every
        other key). The goal is ``goal``, else ``uavPlanner.goal``, else the last item with a
        position, else home. The altitude is ``uavPlanner.altitude_m``, else that of the last
        item with a position above 0 m (relative to home), else 30 m. The clearance is
        ``uavPlanner.clearance_m`` (source ``"file"``), else
        :data:`~uav_planner.mission.DEFAULT_CLEARANCE_M` (source ``"default"``).

    Raises
    ------
    MissionFileError
        A field is missing or malformed, or QGroundControl would not load the file; the message
        names it.
    """
    base, ext, items = _read(path, doc)
    positioned = [(i, e.item) for i, e in enumerate(items.entries) if e.item.has_position]
    if goal is None:
        goal = ext.get("goal")
    if goal is None:
        goal = (positioned[-1][1].lat, positioned[-1][1].lon) if positioned else base.home
    altitude = ext.get("altitude_m")
    if altitude is None:
        altitude = _altitude(positioned, base.home_amsl_m)
    section = doc["mission"]
    info = replace(
        base.info,
        firmware_type=_optional_int(path, "mission.firmwareType", section.get("firmwareType")),
        vehicle_type=_optional_int(path, "mission.vehicleType", section.get("vehicleType")),
        cruise_speed_m_s=_optional_speed(path, "mission.cruiseSpeed", section.get("cruiseSpeed")),
        hover_speed_m_s=_optional_speed(path, "mission.hoverSpeed", section.get("hoverSpeed")),
        doc=json.dumps(doc),
    )
    from_file = "clearance_m" in ext
    return replace(
        base,
        goal=goal,
        altitude_m=altitude,
        clearance_m=ext["clearance_m"] if from_file else DEFAULT_CLEARANCE_M,
        clearance_source="file" if from_file else "default",
        entries=items.entries,
        complex_items=items.complex_items,
        info=info,
    )


def _optional_int(path: Path, where: str, value: Any) -> int | None:
    """A MAV_AUTOPILOT or MAV_TYPE id, read as QGroundControl reads it (``toInt()``)."""
    return None if value is None else int(checks.number(path, where, value, 0, 255))


def _optional_speed(path: Path, where: str, value: Any) -> float | None:
    return None if value is None else checks.non_negative(path, where, value)


def read_plan_items(
    path: str | Path, *, flavour: Flavour = DEFAULT_FLAVOUR, check_mission: bool = True
) -> tuple[list[MissionItem], list[MissionItem], list[MissionItem]]:
    """The mission, fence and rally items of a ``.plan``, as they would be uploaded.

    Each leg between consecutive mission items with a position is checked, exactly, against the
    file's geofence and no-fly zones (with ``uavPlanner.clearance_m`` when the file has it, else
    none) before anything is returned. A route written by this package starts with a TAKEOFF at
    home, so every leg it flies is covered. The items of surveys and corridor scans are sent in
    their place; a DO_JUMP's ``param1`` is its target's sequence number on the wire.

    Parameters
    ----------
    path
        The ``.plan`` file.
    flavour
        With ArduPilot, mission item 0 is home (``MAV_FRAME_GLOBAL_INT``, altitude AMSL), as
        MAVSDK's importer and ArduPilot expect.
    check_mission
        False when the mission items are not to be sent (a fence or rally upload alone): their
        legs are not checked, only that the geofence and no-fly zones make a workspace.

    Returns
    -------
    tuple of three lists of MissionItem
        Mission items (mission_type 0), fence items (1: polygon vertices and circles) and rally
        points (2), each numbered by its position in its list.

    Raises
    ------
    MissionFileError
        The file is not a valid ``.plan``, its geofence and no-fly zones make no workspace, or
        (``check_mission``) a leg of its route leaves the free space, or an item's altitude is
        left to QGroundControl to compute from terrain data (``AltitudeMode`` 3 without one).
    """
    path = Path(path)
    doc = checks.read_json(path)
    if not is_plan(doc):
        raise not_a_plan(path, doc)
    mission = parse_plan(path, doc)
    checks.span(path, mission)
    try:
        if check_mission:
            safety.check_mission(mission)  # the one item check
        elif mission.fence or mission.fence_circles or mission.no_fly or mission.no_fly_circles:
            Workspace.from_mission(mission)
        mission_items = wire_items(mission, flavour)
    except MissionError as e:
        raise MissionFileError.wrap(path, e) from None
    except PlanningError as e:
        raise MissionFileError(
            path,
            "mission.items",
            str(e),
            "plan the route with uav-planner instead of uploading it as it is",
        ) from None
    sets = (mission_items, fence_items(mission), rally_items(mission))
    for kind, its in zip(("mission", "fence", "rally"), sets, strict=True):
        if len(its) > checks.MAX_ITEMS:
            raise MissionFileError(
                path,
                "geoFence" if kind == "fence" else "mission.items",
                f"makes {len(its)} {kind} items, more than the {checks.MAX_ITEMS} that MAVLink "
                "can count",
                "simplify the polygons or split the mission",
            )
    return sets


def write_plan(
    path: str | Path,
    mission: Mission,
    items: list[MissionItem],
    *,
    fence: bool = True,
    flavour: Flavour = DEFAULT_FLAVOUR,
    workspace: Workspace | None = None,
) -> None:
    """Write a QGroundControl ``.plan`` (loadable by QGroundControl and MAVSDK's importer).

    Before anything is written, each leg between consecutive items with a position is checked,
    exactly and at the file's 1e-7° resolution, against the mission's free space (fence minus
    the no-fly zones buffered by the clearance).

    Parameters
    ----------
    path
        Output file; written atomically.
    mission
        Gives home, the geofence, no-fly zones, rally points and the ``uavPlanner`` values.
    items
        Mission items (mission_type 0), e.g. from :func:`~uav_planner.items.route_items`.
    fence
        Write the geofence and no-fly zones (else an empty ``geoFence`` section).
    flavour
        ``mission.firmwareType`` (PX4 12, ArduPilot 3). With ArduPilot, ``items[0]`` must be the
        home item that :func:`~uav_planner.items.route_items` puts first; it is left out,
        as ``plannedHomePosition`` holds home.
    workspace
        The mission's workspace, when one is built already (a plan result's): the legs are
        checked in it. ``None``: built here from ``mission``.

    Raises
    ------
    PlanningError
        A leg of the route leaves the free space; nothing is written.
    MissionError
        The mission itself is unusable (start or goal blocked, no area).
    ValueError
        ``items`` holds a non-mission item, or an ArduPilot list does not start with home.
    """
    if any(it.mission_type != MissionType.MISSION for it in items):
        raise ValueError("write_plan takes mission items only (mission_type 0)")
    if flavour.conventions.home_item:
        if (
            not items
            or items[0].frame != Frame.GLOBAL_INT
            or items[0].command != Command.NAV_WAYPOINT
        ):
            raise ValueError("an ArduPilot item list starts with the home item (GLOBAL_INT)")
        items = items[1:]
    route = np.array([(it.lat, it.lon) for it in items if it.has_position]).reshape(-1, 2)
    zones = mission.fence or mission.fence_circles or mission.no_fly or mission.no_fly_circles
    if len(route) >= 2 and zones:  # without any zone there is no free space to check against
        ws = workspace or Workspace.from_mission(mission)
        ws.check_route(ws.frame.to_local(route))
    doc = _fresh_doc(
        mission,
        [simple_item(i, it) for i, it in enumerate(items)],
        fence=fence,
        firmware_type=flavour.autopilot,
    )
    write_text(Path(path), json.dumps(doc, indent=4, allow_nan=False) + "\n")


def write_plan_mission(
    path: str | Path, mission: Mission, *, flavour: Flavour | None = None
) -> list[str]:
    """Write a mission's entries as a ``.plan``, keeping what the input plan held.

    With :attr:`MissionInfo.doc` (a mission read from a ``.plan``) the file is that document
    with only ``mission.items`` replaced (and ``mission.firmwareType`` when ``flavour`` is
    given): ``groundStation``, the geofence, rally points and every key this package does not
    use stay as they were. A survey or corridor scan whose items are all kept unchanged is
    written back as its own complex item; one whose items changed (a leg inside it rerouted) is
    written as its simple items, and a note says so. A survey planned anew around the zones is
    written as its simple items with its original complex item in ``uavPlanner.surveys``
    (module text), so that the file reads back as that survey. Kept simple items are written as the file
    had them, with ``doJumpId`` renumbered 1..N in QGroundControl's sequence and each DO_JUMP's
    target rewritten to match; new entries carry their ``AltitudeMode``/``Altitude``.

    Without a document (a mission from another format) a new plan is written as
    :func:`write_plan` writes one, with the firmware and vehicle type and speeds of
    :attr:`Mission.info` where it has them. The route is not checked here: that is the
    planner's part.

    Parameters
    ----------
    path
        Output file; written atomically.
    mission
        The mission; its :attr:`~Mission.entries` are the items written.
    flavour
        Overrides the file's ``firmwareType`` (PX4 12, ArduPilot 3); ``None`` keeps
        :attr:`MissionInfo.firmware_type`.

    Returns
    -------
    list of str
        One line for each complex item written as simple items, naming it and why; empty when
        every item was written as it was read.

    Raises
    ------
    ValueError
        A DO_JUMP entry's target is no entry of the mission.
    """
    entries = mission.entries
    if mission.info.format != "plan":  # another format's raw text (a WPL row) is no plan item
        entries = tuple(replace(e, raw=None) for e in entries)
    items, notes, surveys = write_items(entries, mission.complex_items)
    info = mission.info
    if info.doc is not None:
        doc = load_json(info.doc)
        doc["mission"]["items"] = items
        if flavour is not None:
            doc["mission"]["firmwareType"] = flavour.autopilot
        if surveys and not isinstance(doc.get(EXTENSION_KEY), dict):
            doc[EXTENSION_KEY] = {"version": 1}
    else:
        firmware = flavour or DEFAULT_FLAVOUR
        doc = _fresh_doc(
            mission,
            items,
            fence=True,
            firmware_type=(
                info.firmware_type
                if flavour is None and info.firmware_type is not None
                else firmware.autopilot
            ),
            vehicle_type=info.vehicle_type,
            cruise_speed=info.cruise_speed_m_s,
            hover_speed=info.hover_speed_m_s,
        )
        # A whole mission: no goal of ours, so that the plan reads back as its items.
        for key in ("goal", "altitude_m"):
            doc[EXTENSION_KEY].pop(key)
    ext = doc.get(EXTENSION_KEY)
    if isinstance(ext, dict):  # the surveys of this writing only, none of an earlier one
        ext.pop(SURVEYS_KEY, None)
        if surveys:
            ext[SURVEYS_KEY] = surveys
    write_text(Path(path), json.dumps(doc, indent=4, allow_nan=False) + "\n")
    return notes


def _fresh_doc(
    mission: Mission,
    items: list[dict[str, Any]],
    *,
    fence: bool,
    firmware_type: int,
    vehicle_type: int | None = None,
    cruise_speed: float | None = None,
    hover_speed: float | None = None,
) -> dict[str, Any]:
    """A new ``.plan`` document (QGroundControl's format, with this package's key)."""
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "uav-planner",
        "mission": {
            "version": 2,
            "firmwareType": firmware_type,
            "vehicleType": _MAV_TYPE_QUADROTOR if vehicle_type is None else vehicle_type,
            "globalPlanAltitudeMode": 1,
            "cruiseSpeed": 15 if cruise_speed is None else cruise_speed,
            "hoverSpeed": 5 if hover_speed is None else hover_speed,
            "plannedHomePosition": [mission.home[0], mission.home[1], mission.home_amsl_m],
            "items": items,
        },
        "geoFence": _geofence_doc(mission) if fence else _geofence_doc(None),
        "rallyPoints": {"version": 2, "points": [list(p) for p in mission.rally]},
        EXTENSION_KEY: {
            "version": 1,
            "name": mission.name,
            "goal": list(mission.goal),
            "altitude_m": mission.altitude_m,
            "clearance_m": mission.clearance_m,
        },
    }


# --- reading -------------------------------------------------------------------------------------


def _read(path: Path, doc: dict[str, Any]) -> tuple[Mission, dict[str, Any], PlanItems]:
    """The file's mission with the goal at home, its ``uavPlanner`` values and its items."""
    version = doc.get("version")
    if version is not None and version != 1:
        raise MissionFileError(
            path,
            "version",
            f"is {checks.shown(version)}: QGroundControl loads .plan files of version 1 only",
            "save the plan from QGroundControl",
        )
    section = _section(path, doc, "mission")
    home_lat, home_lon, home_amsl = _home(path, section)
    notes: tuple[str, ...] = ()
    if home_amsl is None:
        home_amsl = 0.0
        notes = ("mission.plannedHomePosition has no altitude (null): home is taken at 0 m AMSL",)
    ext = _extension(path, doc)
    items = read_items(path, section)
    raw_ext = doc.get(EXTENSION_KEY)
    items, restored = restore_replanned(
        path,
        f"{EXTENSION_KEY}.{SURVEYS_KEY}",
        section.get("items", []),
        items,
        raw_ext.get(SURVEYS_KEY) if isinstance(raw_ext, dict) else None,
    )
    notes += tuple(restored)
    fence, no_fly, fence_circles, no_fly_circles = _geofence(path, doc)
    base = Mission(
        name=ext.get("name", checks.printable(path.stem, checks.MAX_NAME_CHARS)),
        home=(home_lat, home_lon),
        goal=(home_lat, home_lon),
        altitude_m=DEFAULT_ALTITUDE_M,
        clearance_m=ext.get("clearance_m", 0.0),
        fence=fence,
        no_fly=no_fly,
        fence_circles=fence_circles,
        no_fly_circles=no_fly_circles,
        origin=(home_lat, home_lon, 0.0),
        home_amsl_m=home_amsl,
        rally=_rally(path, doc),
        info=MissionInfo(format="plan", notes=notes),
    )
    return base, ext, items


def not_a_plan(path: Path, doc: Any) -> MissionFileError:
    """The error for a JSON document that is not a ``.plan`` (names its ``fileType``)."""
    kind = doc.get("fileType") if isinstance(doc, dict) else None
    what = f"fileType is {checks.shown(kind)}" if kind is not None else "has no fileType"
    return MissionFileError(
        path, "fileType", f'{what}, expected "Plan": not a QGroundControl .plan'
    )


def _section(path: Path, doc: dict[str, Any], key: str) -> dict[str, Any]:
    value = doc.get(key)
    if not isinstance(value, dict):
        what = "missing" if value is None else "must be an object"
        raise MissionFileError(path, key, what)
    return value


def _home(path: Path, mission: dict[str, Any]) -> tuple[float, float, float | None]:
    """Home ``(lat, lon, AMSL altitude)``; the altitude is ``None`` where the file has null."""
    where = "mission.plannedHomePosition"
    home = mission.get("plannedHomePosition")
    if home is None:
        raise MissionFileError(
            path, where, "missing; the start is the planned home position", "set it in QGC"
        )
    if not isinstance(home, list) or len(home) < 2:
        raise MissionFileError(path, where, "expected [lat, lon, altitude AMSL]")
    lat, lon = checks.latlon(path, where, home[0], home[1])
    if len(home) > 2 and home[2] is None:  # QGC reads a null altitude as unknown (NaN)
        return lat, lon, None
    amsl = checks.altitude(path, f"{where}[2]", home[2]) if len(home) > 2 else 0.0
    return lat, lon, amsl


def _extension(path: Path, doc: dict[str, Any]) -> dict[str, Any]:
    """The checked ``uavPlanner`` values (only the keys present)."""
    ext = doc.get(EXTENSION_KEY)
    if ext is None:
        return {}
    if not isinstance(ext, dict):
        raise MissionFileError(path, EXTENSION_KEY, "must be an object")
    out: dict[str, Any] = {}
    if "name" in ext:
        out["name"] = checks.name(path, f"{EXTENSION_KEY}.name", ext["name"])
    if ext.get("goal") is not None:
        goal = ext["goal"]
        if not isinstance(goal, list) or len(goal) < 2:
            raise MissionFileError(path, f"{EXTENSION_KEY}.goal", "expected [lat, lon]")
        out["goal"] = checks.latlon(path, f"{EXTENSION_KEY}.goal", goal[0], goal[1])
    if ext.get("altitude_m") is not None:
        where = f"{EXTENSION_KEY}.altitude_m"
        out["altitude_m"] = checks.flight_altitude(path, where, ext["altitude_m"])
    if ext.get("clearance_m") is not None:
        where = f"{EXTENSION_KEY}.clearance_m"
        out["clearance_m"] = checks.clearance(path, where, ext["clearance_m"])
    return out


def _altitude(positioned: list[tuple[int, MissionItem]], home_amsl: float) -> float:
    """The altitude above home of the last item with a position above home, else the default."""
    for _, it in reversed(positioned):
        if it.frame == Frame.GLOBAL_RELATIVE_ALT_INT:
            alt = it.z
        elif it.frame == Frame.GLOBAL_INT:
            alt = it.z - home_amsl
        else:
            continue
        if alt > 0:
            return float(alt)
    return DEFAULT_ALTITUDE_M


def _geofence(
    path: Path, doc: dict[str, Any]
) -> tuple[tuple[Ring, ...], tuple[Ring, ...], tuple[GeoCircle, ...], tuple[GeoCircle, ...]]:
    """Inclusion polygons, exclusion polygons, inclusion circles, exclusion circles."""
    fence = doc.get("geoFence")
    if fence is None:
        return (), (), (), ()
    if not isinstance(fence, dict):
        raise MissionFileError(path, "geoFence", "must be an object")
    rings: dict[bool, list[Ring]] = {True: [], False: []}
    circles: dict[bool, list[GeoCircle]] = {True: [], False: []}
    budget = checks.Budget(path)
    for i, poly in enumerate(checks.array(path, "geoFence.polygons", fence.get("polygons", []))):
        where = f"geoFence.polygons[{i}]"
        inclusion = _inclusion(path, where, poly)
        pts = budget.ring(f"{where}.polygon", poly.get("polygon"))
        latlons = [_latlon_pair(path, f"{where}.polygon[{k}]", v) for k, v in enumerate(pts)]
        rings[inclusion].append(checks.ring(path, where, latlons))
    for i, circ in enumerate(checks.array(path, "geoFence.circles", fence.get("circles", []))):
        where = f"geoFence.circles[{i}]"
        inclusion = _inclusion(path, where, circ)
        budget.zone(where)
        body = circ.get("circle")
        if not isinstance(body, dict):
            raise MissionFileError(path, f"{where}.circle", "missing {center, radius}")
        center = _latlon_pair(path, f"{where}.circle.center", body.get("center"))
        radius = checks.radius(path, f"{where}.circle.radius", body.get("radius"))
        circles[inclusion].append(GeoCircle(center, radius))
    return tuple(rings[True]), tuple(rings[False]), tuple(circles[True]), tuple(circles[False])


def _inclusion(path: Path, where: str, entry: Any) -> bool:
    if not isinstance(entry, dict):
        raise MissionFileError(path, where, "must be an object")
    inclusion = entry.get("inclusion", True)
    if not isinstance(inclusion, bool):
        raise MissionFileError(path, f"{where}.inclusion", "expected true or false")
    return inclusion


def _latlon_pair(path: Path, where: str, value: Any) -> LatLon:
    if not isinstance(value, list) or len(value) < 2:
        raise MissionFileError(path, where, f"expected [lat, lon], got {checks.shown(value)}")
    return checks.latlon(path, where, value[0], value[1])


def _rally(path: Path, doc: dict[str, Any]) -> tuple[tuple[float, float, float], ...]:
    rally = doc.get("rallyPoints")
    if rally is None:
        return ()
    if not isinstance(rally, dict):
        raise MissionFileError(path, "rallyPoints", "must be an object")
    out = []
    points = checks.array(path, "rallyPoints.points", rally.get("points", []), checks.MAX_ITEMS)
    for i, p in enumerate(points):
        where = f"rallyPoints.points[{i}]"
        lat, lon = _latlon_pair(path, where, p)
        alt = checks.altitude(path, f"{where}[2]", p[2]) if len(p) > 2 else 0.0
        out.append((lat, lon, alt))
    return tuple(out)


# --- writing -------------------------------------------------------------------------------------


def _geofence_doc(mission: Mission | None) -> dict[str, Any]:
    polygons: list[dict[str, Any]] = []
    circles: list[dict[str, Any]] = []
    if mission is not None:
        for inclusion, rings in ((True, mission.fence), (False, mission.no_fly)):
            polygons += [
                {
                    "version": 1,
                    "inclusion": inclusion,
                    "fenceAction": 2,
                    "polygon": [[lat, lon] for lat, lon in ring],
                }
                for ring in rings
            ]
        for inclusion, geo in ((True, mission.fence_circles), (False, mission.no_fly_circles)):
            circles += [
                {
                    "version": 1,
                    "inclusion": inclusion,
                    "circle": {"center": list(c.center), "radius": c.radius_m},
                }
                for c in geo
            ]
    return {"version": 2, "polygons": polygons, "circles": circles}
