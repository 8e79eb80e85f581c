"""Upload a planned route with its geofence and rally points, in the vehicle's own conventions."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..items import DEFAULT_ACCEPTANCE_RADIUS_M, fence_items, rally_items
from ..mission import FinalAction
from ..vocabulary import MissionType, mission_type_name
from .client import Vehicle
from .safety import check_route

if TYPE_CHECKING:
    from ..planning.planners import PlanResult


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
    acceptance_radius_m: float = DEFAULT_ACCEPTANCE_RADIUS_M,
    progress: Callable[[int, int], None] | None = None,
) -> UploadReport:
    """Upload ``result``'s route, then its geofence and rally points, each read back to verify.

    The route is shaped in the vehicle's own conventions.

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
    sets = [(MissionType.MISSION, items)]
    if fence:
        sets += [(MissionType.FENCE, geofence), (MissionType.RALLY, rally_items(result.mission))]
    counts = {}
    for mission_type, batch in sets:
        vehicle.upload(batch, mission_type, verify=verify, progress=progress)
        counts[mission_type_name(mission_type)] = len(batch)
    return UploadReport(vehicle.target[0], vehicle.flavour.value, counts, verify)
