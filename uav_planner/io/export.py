"""A planned route leaves the program here as a ``.plan``, ``.waypoints`` or ``.geojson`` file.

``.waypoints`` is the QGC WPL 110 text format.

Every leg the items fly (RTL home included) is checked again, exactly and in WGS84, against the
fence and the buffered no-fly zones just before it is written
(:func:`~uav_planner.geometry.safety.check_items`); a violation raises and leaves no file behind.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import MissionFileError, UavPlannerError
from ..geometry.safety import check_items, check_mission
from ..items import DEFAULT_STYLE, RouteStyle, fence_items
from ..mission import Flavour, Mission, MissionItem
from . import load_mission
from .atomic import write_bytes
from .geojson import write_geojson
from .qgc_plan import write_plan
from .wpl import write_wpl

if TYPE_CHECKING:
    from ..planning.result import PlanResult

OUTPUT_SUFFIXES = (".plan", ".waypoints", ".geojson")
"""File types :func:`write_mission` writes."""


def write_mission(
    path: str | Path,
    result: PlanResult,
    *,
    fence: bool = True,
    style: RouteStyle = DEFAULT_STYLE,
) -> Path:
    """Write ``result``'s smoothed route to ``path``, by its suffix.

    Parameters
    ----------
    path
        ``.plan`` (mission items, geofence, rally points), ``.waypoints`` (QGC WPL 110 mission
        items) or ``.geojson`` (the route, start, goal and zones).
    result
        A successful plan.
    fence
        Include the geofence in a ``.plan``.
    style
        The final action, acceptance radius, autopilot and speed, as for
        :meth:`~uav_planner.planning.result.PlanResult.mission_items` (a ``.plan``'s
        ``firmwareType`` is its flavour's).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    PlanningError
        No route, or a leg fails the safety check (nothing is written).
    UavPlannerError
        An unsupported suffix.
    """
    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in OUTPUT_SUFFIXES:
        raise UavPlannerError(
            f"{out}: cannot write {suffix or 'a file without suffix'}; use {', '.join(OUTPUT_SUFFIXES)}"
        )
    items = result.mission_items(style=style)
    # The items as they will fly, against the fence as it will be sent (1e-7°), in WGS84: the
    # one independent check of every item list that leaves.
    check_items(
        items,
        fence_items(result.mission),
        clearance_m=result.mission.clearance_m,
        consequence="nothing was written",
    )
    # The file's own check of its route is made in the workspace the route was planned in:
    # building it again takes longer than the exact planner's whole query on a city.
    ws = result.workspace
    if suffix == ".plan":
        write_plan(out, result.mission, items, fence=fence, flavour=style.flavour, workspace=ws)
    elif suffix == ".geojson":
        write_geojson(out, result.mission, result.waypoints(), workspace=ws)
    else:
        write_wpl(out, items)
    return out


ROUTED_SUFFIXES = (".plan", ".waypoints", ".txt")
"""File types :func:`write_routed` writes: a whole mission goes out as a ``.plan`` or WPL 110."""


def write_routed(
    path: str | Path, mission: Mission, *, flavour: Flavour | None = None
) -> tuple[Path, list[str]]:
    """Write a whole mission (a routed one's items) to ``path``: ``.plan`` or WPL 110 by suffix.

    Every leg the items fly, the return home included, is checked again first
    (:func:`~uav_planner.geometry.safety.check_items`): none may touch a zone or leave the fence.

    Parameters
    ----------
    path
        ``.plan`` (QGroundControl), ``.waypoints`` or ``.txt`` (QGC WPL 110).
    mission
        The mission, with its entries.
    flavour
        The autopilot conventions of a ``.plan`` (its ``firmwareType``); default: the input
        file's. A WPL 110 file is always in ArduPilot's layout (home at row 0).

    Returns
    -------
    tuple
        The file written, and what the writer had to change (a survey written as its simple
        items, as a leg inside it was rerouted), one line each. A ``.plan`` keeps each survey
        planned anew around the zones in ``uavPlanner.surveys`` (:mod:`.qgc_plan`), so that it
        reads back as that survey.

    Raises
    ------
    PlanningError
        A leg fails the check; nothing is written.
    MissionFileError
        The suffix is not one of :data:`ROUTED_SUFFIXES`.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in ROUTED_SUFFIXES:
        raise MissionFileError(
            path, "", "a whole mission is written as a .plan or .waypoints file", "change --out"
        )
    check_mission(mission, upload=False, consequence="nothing was written")
    if suffix == ".plan":
        from .qgc_plan import write_plan_mission

        return path, write_plan_mission(path, mission, flavour=flavour)
    from .wpl_mission import write_wpl_mission

    write_wpl_mission(path, mission)
    return path, []


def write_held(
    path: str | Path, mission: Mission, items: list[MissionItem], flavour: Flavour
) -> Path:
    """Write what a vehicle holds as a ``.plan``, only if this tool reads it back.

    The mission's legs are checked against the fence as every written route is
    (:func:`~.qgc_plan.write_plan`), and a trial copy is read first: what a vehicle holds need
    not make a mission (a PX4 vehicle with a fence but no mission has no home, one without a
    fence has nothing that bounds the area).

    Raises
    ------
    PlanningError
        A leg of the vehicle's mission leaves its own geofence (nothing is written).
    MissionFileError
        The plan would not read back; nothing is written.
    """
    out = Path(path)
    with tempfile.TemporaryDirectory() as tmp:
        trial = Path(tmp) / out.name
        write_plan(trial, mission, items, flavour=flavour)
        try:
            load_mission(trial)
        except MissionFileError as e:
            raise MissionFileError(
                out,
                "",
                f"the vehicle's items make a plan this tool cannot read back ({e.where}: "
                f"{e.what}); nothing was written",
                "download each list as .waypoints with --type mission, fence or rally",
            ) from None
        write_bytes(out, trial.read_bytes())
    return out
