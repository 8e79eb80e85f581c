"""Mission items (MISSION_ITEM_INT content) for a planned route, the geofence and rally points.

Positions are integer degrees·1e7 (``x`` = latitude, ``y`` = longitude); ``z`` is metres in the
item's frame. Sequence numbers are the items' positions in their list.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike

from ..mission import Mission

MAV_FRAME_GLOBAL = 0
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_GLOBAL_INT = 5
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_UNLIM = 17
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_NAV_FENCE_RETURN_POINT = 5000
MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION = 5003
MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION = 5004
MAV_CMD_NAV_RALLY_POINT = 5100

MISSION_TYPE_MISSION = 0
MISSION_TYPE_FENCE = 1
MISSION_TYPE_RALLY = 2

POSITION_COMMANDS = frozenset(
    {MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_LAND, MAV_CMD_NAV_TAKEOFF}
)
"""NAV commands whose x/y are a position the vehicle flies to."""


class Flavour(Enum):
    """Autopilot conventions: ArduPilot reserves mission item 0 for home; PX4 does not."""

    PX4 = "px4"
    ARDUPILOT = "ardupilot"


class FinalAction(Enum):
    """What the vehicle does at the end of the route."""

    LAND = "land"
    RTL = "rtl"
    LOITER = "loiter"


@dataclass(frozen=True)
class MissionItem:
    """One mission item, as carried by MISSION_ITEM_INT.

    Attributes
    ----------
    command
        MAV_CMD id.
    frame
        MAV_FRAME id.
    x, y
        Latitude and longitude in degrees·1e7 (positions), else as the command defines.
    z
        Altitude in metres in ``frame`` (relative to home for ``GLOBAL_RELATIVE_ALT_INT``).
    param1, param2, param3, param4
        Command parameters (NaN where unused).
    autocontinue
        Whether the vehicle goes on to the next item by itself.
    mission_type
        0 mission, 1 fence, 2 rally.
    """

    command: int
    frame: int
    x: int = 0
    y: int = 0
    z: float = 0.0
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    autocontinue: bool = True
    mission_type: int = MISSION_TYPE_MISSION

    @property
    def lat(self) -> float:
        """Latitude, degrees."""
        return self.x / 1e7

    @property
    def lon(self) -> float:
        """Longitude, degrees."""
        return self.y / 1e7

    @property
    def has_position(self) -> bool:
        """Whether x/y are a position to fly to."""
        return self.command in POSITION_COMMANDS and not (self.x == 0 and self.y == 0)


_LOCAL_FRAMES = frozenset({1, 4, 7, 8, 9, 12, 13, 20, 21})
_MISSION_FRAMES = frozenset({MAV_FRAME_MISSION})


def position_scale(frame: int) -> float:
    """How MISSION_ITEM_INT scales x/y in ``frame`` relative to the float MISSION_ITEM (and to a
    QGC WPL file): 1e7 for global frames (degrees·1e7), 1e4 for local frames (metres·1e4), 1 for
    MAV_FRAME_MISSION, whose x/y are plain parameters."""
    if frame in _MISSION_FRAMES:
        return 1.0
    if frame in _LOCAL_FRAMES:
        return 1e4
    return 1e7


def deg_e7(value: float) -> int:
    """Degrees to the int32 degrees·1e7 of MISSION_ITEM_INT (rounded to nearest)."""
    return round(value * 1e7)


def route_items(
    waypoints: ArrayLike,
    mission: Mission,
    *,
    final_action: FinalAction = FinalAction.LAND,
    acceptance_radius_m: float = 2.0,
    flavour: Flavour = Flavour.PX4,
) -> list[MissionItem]:
    """Mission items that fly ``waypoints`` at the mission altitude.

    Parameters
    ----------
    waypoints
        ``(N, 2)`` ``(lat, lon)`` degrees from start to goal, both included.
    mission
        Gives home and the altitude above home.
    final_action
        LAND at the goal, RTL, or LOITER at the goal.
    acceptance_radius_m
        Waypoint acceptance radius (param2 of NAV_WAYPOINT), metres.
    flavour
        With ArduPilot, item 0 is home (frame GLOBAL, AMSL altitude) as its firmware expects.

    Returns
    -------
    list of MissionItem
        [home (ArduPilot)], TAKEOFF at home, one WAYPOINT per waypoint after the start, final action.
    """
    wp = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
    alt = float(mission.altitude_m)
    rel = MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    home_lat, home_lon = deg_e7(mission.home[0]), deg_e7(mission.home[1])
    items: list[MissionItem] = []
    if flavour is Flavour.ARDUPILOT:
        items.append(
            MissionItem(
                MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_INT, home_lat, home_lon, mission.home_amsl_m
            )
        )
    items.append(MissionItem(MAV_CMD_NAV_TAKEOFF, rel, home_lat, home_lon, alt, param4=math.nan))
    for lat, lon in wp[1:]:
        items.append(
            MissionItem(
                MAV_CMD_NAV_WAYPOINT,
                rel,
                deg_e7(lat),
                deg_e7(lon),
                alt,
                param1=0.0,
                param2=acceptance_radius_m,
                param3=0.0,
                param4=math.nan,
            )
        )
    goal_lat, goal_lon = deg_e7(wp[-1, 0]), deg_e7(wp[-1, 1])
    if final_action is FinalAction.LAND:
        items.append(MissionItem(MAV_CMD_NAV_LAND, rel, goal_lat, goal_lon, 0.0, param4=math.nan))
    elif final_action is FinalAction.RTL:
        items.append(MissionItem(MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_FRAME_MISSION))
    else:
        items.append(
            MissionItem(MAV_CMD_NAV_LOITER_UNLIM, rel, goal_lat, goal_lon, alt, param4=math.nan)
        )
    return items


def fence_items(mission: Mission) -> list[MissionItem]:
    """The geofence as FENCE items: one vertex item per polygon vertex (param1 = vertex count),
    one item per circle (param1 = radius, metres)."""
    items: list[MissionItem] = []

    def polygon(ring: tuple[tuple[float, float], ...], command: int) -> None:
        for lat, lon in ring:
            items.append(
                MissionItem(
                    command,
                    MAV_FRAME_GLOBAL,
                    deg_e7(lat),
                    deg_e7(lon),
                    0.0,
                    param1=float(len(ring)),
                    mission_type=MISSION_TYPE_FENCE,
                )
            )

    for ring in mission.fence:
        polygon(ring, MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION)
    for ring in mission.no_fly:
        polygon(ring, MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
    for circles, command in (
        (mission.fence_circles, MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION),
        (mission.no_fly_circles, MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION),
    ):
        for c in circles:
            items.append(
                MissionItem(
                    command,
                    MAV_FRAME_GLOBAL,
                    deg_e7(c.center[0]),
                    deg_e7(c.center[1]),
                    0.0,
                    param1=c.radius_m,
                    mission_type=MISSION_TYPE_FENCE,
                )
            )
    return items


def rally_items(mission: Mission) -> list[MissionItem]:
    """Rally points as RALLY_POINT items (altitude relative to home, metres)."""
    return [
        MissionItem(
            MAV_CMD_NAV_RALLY_POINT,
            MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            deg_e7(lat),
            deg_e7(lon),
            alt,
            mission_type=MISSION_TYPE_RALLY,
        )
        for lat, lon, alt in mission.rally
    ]
