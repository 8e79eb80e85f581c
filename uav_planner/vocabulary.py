"""The MAVLink vocabulary of mission items as ``IntEnum``s.

Mission types, frames, commands and autopilots.

The values are pymavlink's own constants, taken from the generated MAVLink 2 ``common`` dialect
module. That module is imported directly, never through ``pymavlink.mavutil``, so this module (and
everything in ``io/`` and ``planning/`` that uses it) neither imports ``mavutil`` nor needs
``MAVLINK20`` set; :mod:`uav_planner.mavlink` gives each link a MAVLink 2 codec of its own.

The members are ints, so they compare equal to the numbers on the wire and in files. Items read
from a vehicle or a file may carry values outside these enums (a command this package does not
use); they stay plain ints.
"""

from __future__ import annotations

from enum import IntEnum

from pymavlink.dialects.v20 import common as mavlink


class MissionType(IntEnum):
    """MAV_MISSION_TYPE: which of a vehicle's item lists a transfer is about."""

    MISSION = mavlink.MAV_MISSION_TYPE_MISSION
    FENCE = mavlink.MAV_MISSION_TYPE_FENCE
    RALLY = mavlink.MAV_MISSION_TYPE_RALLY
    ALL = mavlink.MAV_MISSION_TYPE_ALL
    """Every type at once (MISSION_CLEAR_ALL only)."""


class Frame(IntEnum):
    """MAV_FRAME: the coordinate frame of an item's x, y and z."""

    GLOBAL = mavlink.MAV_FRAME_GLOBAL
    LOCAL_NED = mavlink.MAV_FRAME_LOCAL_NED
    MISSION = mavlink.MAV_FRAME_MISSION
    GLOBAL_RELATIVE_ALT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    LOCAL_ENU = mavlink.MAV_FRAME_LOCAL_ENU
    GLOBAL_INT = mavlink.MAV_FRAME_GLOBAL_INT
    GLOBAL_RELATIVE_ALT_INT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    LOCAL_OFFSET_NED = mavlink.MAV_FRAME_LOCAL_OFFSET_NED
    BODY_NED = mavlink.MAV_FRAME_BODY_NED
    BODY_OFFSET_NED = mavlink.MAV_FRAME_BODY_OFFSET_NED
    GLOBAL_TERRAIN_ALT = mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT
    GLOBAL_TERRAIN_ALT_INT = mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT
    BODY_FRD = mavlink.MAV_FRAME_BODY_FRD
    LOCAL_FRD = mavlink.MAV_FRAME_LOCAL_FRD
    LOCAL_FLU = mavlink.MAV_FRAME_LOCAL_FLU


class Command(IntEnum):
    """MAV_CMD: the commands this package puts in items or sends as COMMAND_LONG."""

    NAV_WAYPOINT = mavlink.MAV_CMD_NAV_WAYPOINT
    NAV_LOITER_UNLIM = mavlink.MAV_CMD_NAV_LOITER_UNLIM
    NAV_RETURN_TO_LAUNCH = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
    NAV_LAND = mavlink.MAV_CMD_NAV_LAND
    NAV_TAKEOFF = mavlink.MAV_CMD_NAV_TAKEOFF
    NAV_VTOL_TAKEOFF = mavlink.MAV_CMD_NAV_VTOL_TAKEOFF
    DO_CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED
    DO_JUMP = mavlink.MAV_CMD_DO_JUMP
    DO_SET_CAM_TRIGG_DIST = mavlink.MAV_CMD_DO_SET_CAM_TRIGG_DIST
    IMAGE_START_CAPTURE = mavlink.MAV_CMD_IMAGE_START_CAPTURE
    DO_SET_MISSION_CURRENT = mavlink.MAV_CMD_DO_SET_MISSION_CURRENT
    MISSION_START = mavlink.MAV_CMD_MISSION_START
    COMPONENT_ARM_DISARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
    NAV_FENCE_RETURN_POINT = mavlink.MAV_CMD_NAV_FENCE_RETURN_POINT
    NAV_FENCE_POLYGON_VERTEX_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
    NAV_FENCE_POLYGON_VERTEX_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
    NAV_FENCE_CIRCLE_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
    NAV_FENCE_CIRCLE_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
    NAV_RALLY_POINT = mavlink.MAV_CMD_NAV_RALLY_POINT


class Autopilot(IntEnum):
    """MAV_AUTOPILOT: the firmware a heartbeat names (also a ``.plan``'s ``firmwareType``)."""

    ARDUPILOTMEGA = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    INVALID = mavlink.MAV_AUTOPILOT_INVALID
    """Not an autopilot: a ground station's heartbeat."""
    PX4 = mavlink.MAV_AUTOPILOT_PX4


GLOBAL_FRAMES = frozenset(
    {
        Frame.GLOBAL,
        Frame.GLOBAL_RELATIVE_ALT,
        Frame.GLOBAL_INT,
        Frame.GLOBAL_RELATIVE_ALT_INT,
        Frame.GLOBAL_TERRAIN_ALT,
        Frame.GLOBAL_TERRAIN_ALT_INT,
    }
)
"""Frames whose x/y are latitude and longitude."""

INT_FRAMES: dict[int, int] = {
    Frame.GLOBAL: Frame.GLOBAL_INT,
    Frame.GLOBAL_RELATIVE_ALT: Frame.GLOBAL_RELATIVE_ALT_INT,
    Frame.GLOBAL_TERRAIN_ALT: Frame.GLOBAL_TERRAIN_ALT_INT,
}
"""A float global frame (as files and MISSION_ITEM carry them) → its MISSION_ITEM_INT twin."""

LOCAL_FRAMES = frozenset(
    {
        Frame.LOCAL_NED,
        Frame.LOCAL_ENU,
        Frame.LOCAL_OFFSET_NED,
        Frame.BODY_NED,
        Frame.BODY_OFFSET_NED,
        Frame.BODY_FRD,
        Frame.LOCAL_FRD,
        Frame.LOCAL_FLU,
    }
)
"""Frames whose x/y are metres."""

POSITION_COMMANDS = frozenset(
    {Command.NAV_WAYPOINT, Command.NAV_LOITER_UNLIM, Command.NAV_LAND, Command.NAV_TAKEOFF}
)
"""NAV commands whose x/y are a position the vehicle flies to."""

LOCATION_COMMANDS = frozenset({*range(16, 20), 21, 22, 30, 31, 82, 84, 85, 94})
"""NAV commands whose x/y/z are a location: WAYPOINT, LOITER_UNLIM/TURNS/TIME, LAND, TAKEOFF,
CONTINUE_AND_CHANGE_ALT, LOITER_TO_ALT, SPLINE_WAYPOINT, VTOL_TAKEOFF/LAND, PAYLOAD_PLACE (the
commands ArduPilot keeps a location for)."""

NAV_LAST = 95
"""MAV_CMD_NAV_LAST: commands up to it are NAV commands (what ArduPilot's ``is_nav_cmd`` tests)."""

POLYGON_FENCE_COMMANDS = frozenset(
    {Command.NAV_FENCE_POLYGON_VERTEX_INCLUSION, Command.NAV_FENCE_POLYGON_VERTEX_EXCLUSION}
)
"""Fence polygon vertices (param1 = the polygon's vertex count)."""

CIRCLE_FENCE_COMMANDS = frozenset(
    {Command.NAV_FENCE_CIRCLE_INCLUSION, Command.NAV_FENCE_CIRCLE_EXCLUSION}
)
"""Fence circles (param1 = radius, metres)."""

FENCE_COMMANDS = frozenset(
    {Command.NAV_FENCE_RETURN_POINT} | POLYGON_FENCE_COMMANDS | CIRCLE_FENCE_COMMANDS
)
"""Every command a FENCE item may carry."""


def mission_type_name(value: int) -> str:
    """The name of a MAV_MISSION_TYPE value in errors and the CLI.

    Parameters
    ----------
    value
        A mission type, possibly one this package does not know.

    Returns
    -------
    str
        ``"mission"``, ``"fence"``, ``"rally"`` or ``"all"``; else the number.
    """
    try:
        return MissionType(value).name.lower()
    except ValueError:
        return str(value)


def position_scale(frame: int) -> float:
    """How MISSION_ITEM_INT scales x/y in ``frame`` relative to the float MISSION_ITEM.

    The same scale holds relative to a QGC WPL file.

    Parameters
    ----------
    frame
        A MAV_FRAME value.

    Returns
    -------
    float
        1e7 for global (and unknown) frames (degrees·1e7), 1e4 for local frames (metres·1e4), 1
        for ``Frame.MISSION``, whose x/y are plain parameters.
    """
    if frame == Frame.MISSION:
        return 1.0
    if frame in LOCAL_FRAMES:
        return 1e4
    return 1e7
