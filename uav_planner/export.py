"""A planned route leaves the program here: as a ``.plan``, ``.waypoints`` (QGC WPL 110) or
``.geojson`` file, or uploaded to a vehicle.

Every leg is checked again, exactly, against the fence and the buffered no-fly zones just before it
is written or sent; a violation raises and leaves no file behind and nothing sent.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from .errors import UavPlannerError
from .io.geojson import write_geojson
from .io.qgc_plan import write_plan
from .io.wpl import write_wpl
from .mavlink.client import Vehicle
from .mavlink.items import (
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_RALLY,
    FinalAction,
    Flavour,
    fence_items,
    rally_items,
)
from .mavlink.safety import check_route
from .mavlink.wire import MISSION_TYPE_NAMES
from .planning.planners import PlanResult

OUTPUT_SUFFIXES = (".plan", ".waypoints", ".geojson")
"""File types :func:`write_mission` writes."""


def write_mission(
    result: PlanResult,
    path: str | Path,
    *,
    fence: bool = True,
    final_action: FinalAction = FinalAction.LAND,
    acceptance_radius_m: float = 2.0,
    flavour: Flavour = Flavour.PX4,
) -> Path:
    """Write ``result``'s smoothed route to ``path``, by its suffix.

    Parameters
    ----------
    result
        A successful plan.
    path
        ``.plan`` (mission items, geofence, rally points), ``.waypoints`` (QGC WPL 110 mission
        items) or ``.geojson`` (the route, start, goal and zones).
    fence
        Include the geofence in a ``.plan``.
    final_action, acceptance_radius_m, flavour
        As for :func:`~uav_planner.mavlink.items.route_items`.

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
    items = result.mission_items(
        final_action=final_action, acceptance_radius_m=acceptance_radius_m, flavour=flavour
    )
    if suffix == ".plan":
        write_plan(out, result.mission, items, fence=fence, flavour=flavour)
    elif suffix == ".geojson":
        write_geojson(out, result.mission, result.waypoints())
    else:
        write_wpl(out, items)
    return out


@dataclass(frozen=True)
class UploadReport:
    """What :func:`upload_plan` sent.

    Attributes
    ----------
    system
        The vehicle's system id.
    flavour
        ``"px4"`` or ``"ardupilot"``, from its heartbeat.
    counts
        Items sent per mission type name (``mission``, ``fence``, ``rally``).
    verified
        Whether each upload was downloaded again and compared item by item.
    """

    system: int
    flavour: str
    counts: dict[str, int]
    verified: bool


def upload_plan(
    vehicle: Vehicle,
    result: PlanResult,
    *,
    fence: bool = True,
    verify: bool = True,
    final_action: FinalAction = FinalAction.LAND,
    acceptance_radius_m: float = 2.0,
    progress: Callable[[int, int], None] | None = None,
) -> UploadReport:
    """Upload ``result``'s route (in the vehicle's own conventions), then its geofence and rally
    points, each verified by reading it back.

    The route's legs are checked again against the mission's free space before anything is sent.

    Raises
    ------
    PlanningError
        No route, or the route fails the safety check (nothing is sent).
    MavlinkError
        A transfer failed or did not verify.
    """
    items = result.mission_items(
        final_action=final_action, acceptance_radius_m=acceptance_radius_m, flavour=vehicle.flavour
    )
    geofence = fence_items(result.mission)
    # As the items will fly: rounded to 1e-7°, against the zones grown by the clearance.
    check_route(items, geofence, clearance_m=result.mission.clearance_m)
    sets = [(MISSION_TYPE_MISSION, items)]
    if fence:
        sets += [(MISSION_TYPE_FENCE, geofence), (MISSION_TYPE_RALLY, rally_items(result.mission))]
    counts = {}
    for mission_type, batch in sets:
        vehicle.upload(batch, mission_type, verify=verify, progress=progress)
        counts[MISSION_TYPE_NAMES[mission_type]] = len(batch)
    return UploadReport(vehicle.target[0], vehicle.flavour.value, counts, verify)
