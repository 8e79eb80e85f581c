"""Download what a vehicle holds (mission, geofence, rally points) as one mission.

Writing it to a file is :func:`uav_planner.io.export.write_held`: nothing here touches files.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence

from ..errors import MavlinkError, MavlinkResult
from ..geometry.safety import fence_zones
from ..items import home_item
from ..mission import DEFAULT_ALTITUDE_M, Flavour, Mission, MissionItem
from ..vocabulary import Command, MissionType, mission_type_name
from .client import Vehicle

log = logging.getLogger(__name__)


def vehicle_mission(
    mission: Sequence[MissionItem],
    fence: Sequence[MissionItem],
    rally: Sequence[MissionItem],
    *,
    flavour: Flavour,
    name: str = "vehicle",
) -> tuple[Mission, list[MissionItem]]:
    """The mission a vehicle's items describe, and its mission items ready to be written.

    Parameters
    ----------
    mission, fence, rally
        The items as downloaded.
    flavour
        ArduPilot: item 0 is home (its AMSL altitude included). PX4: home is the first item with
        a position (its AMSL altitude unknown: 0).
    name
        The mission's name.

    Returns
    -------
    tuple of Mission and list of MissionItem
        Home, goal (the last item with a position), take-off altitude, the fence's zones and
        the rally points; and the mission items (for ArduPilot, home first, as
        :func:`~uav_planner.items.route_items` makes it).

    Raises
    ------
    MissionError
        The fence items do not describe polygons (a vertex run of the wrong length).
    """
    positioned = [it for it in mission if it.has_position]
    amsl = 0.0
    home_first = flavour.conventions.home_item
    if home_first and mission:
        home = (mission[0].lat, mission[0].lon)
        amsl = mission[0].z
    elif positioned:
        home = (positioned[0].lat, positioned[0].lon)
    else:
        home = (0.0, 0.0)
    goal = (positioned[-1].lat, positioned[-1].lon) if positioned else home
    takeoff = [it.z for it in mission if it.command == Command.NAV_TAKEOFF]
    inside, outside, inside_c, outside_c = fence_zones(fence)
    result = Mission(
        name=name,
        home=home,
        goal=goal,
        altitude_m=takeoff[0] if takeoff and takeoff[0] > 0 else DEFAULT_ALTITUDE_M,
        fence=tuple(inside),
        no_fly=tuple(outside),
        fence_circles=tuple(inside_c),
        no_fly_circles=tuple(outside_c),
        home_amsl_m=amsl,
        rally=tuple((it.lat, it.lon, it.z) for it in rally),
    )
    items = list(mission)
    if home_first:
        items = [home_item(result), *items[1:]] if items else [home_item(result)]
    return result, items


def download_held(
    vehicle: Vehicle,
    *,
    progress: Callable[[int, int], None] | None = None,
    timeout_s: float | None = None,
) -> tuple[Mission, list[MissionItem], dict[str, int]]:
    """Download the mission, geofence and rally points: the mission they make, its items.

    A vehicle that refuses the rally download (PX4 has no rally points) gives none.

    Parameters
    ----------
    vehicle
        The connected vehicle.
    progress
        Told ``(done, total)`` items of each download.
    timeout_s
        Overall bound on the three downloads, seconds (None: each by its own deadline).

    Returns
    -------
    tuple
        The mission and its mission items (:func:`vehicle_mission`), and the items downloaded
        per mission type name.

    Raises
    ------
    MavlinkError
        A download failed.
    MissionError
        The fence items do not describe polygons and circles.
    """
    started = time.monotonic()
    got: dict[int, list[MissionItem]] = {}
    for mission_type in (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY):
        left = None if timeout_s is None else timeout_s - (time.monotonic() - started)
        try:
            got[mission_type] = vehicle.download(mission_type, progress=progress, timeout_s=left)
        except MavlinkError as e:
            if mission_type != MissionType.RALLY or e.result >= MavlinkResult.TIMEOUT:
                raise
            log.warning("the vehicle refused the rally download (%s): none written", e.result.name)
            got[mission_type] = []
    mission, items = vehicle_mission(
        got[MissionType.MISSION],
        got[MissionType.FENCE],
        got[MissionType.RALLY],
        flavour=vehicle.flavour,
        name=f"vehicle {vehicle.target[0]}",
    )
    return mission, items, {mission_type_name(t): len(v) for t, v in got.items()}
