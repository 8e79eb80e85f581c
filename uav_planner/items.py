"""The mission items of a :class:`~uav_planner.mission.Mission`: route, geofence, rally points.

The route is shaped per autopilot flavour.

Positions are integer degrees·1e7 (``x`` = latitude, ``y`` = longitude); ``z`` is metres in the
item's frame. Sequence numbers are the items' positions in their list.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from .errors import MissionError, OptionsError
from .mission import DEFAULT_FLAVOUR, FinalAction, Flavour, Mission, MissionItem, deg_e7
from .track import TAKEOFF_COMMANDS, repeats_forever
from .vocabulary import NAV_LAST, Command, Frame, MissionType

DEFAULT_ACCEPTANCE_RADIUS_M = 2.0
"""Waypoint acceptance radius (param2 of NAV_WAYPOINT) when none is given, metres: PX4's
NAV_ACC_RAD and ArduPilot's WPNAV_RADIUS default."""
DEFAULT_TURN_RADIUS_M = 5.0
"""Corner radius of a smoothed route when none is given, metres."""
STOP_HOLD_S = 1.0
"""Hold time (param1 of NAV_WAYPOINT) of a waypoint the vehicle must reach exactly, seconds: with
a hold, PX4 and ArduPilot fly to the waypoint itself instead of turning within the acceptance
radius (ArduPilot counts whole seconds)."""
SPEED_TYPE_GROUND = 1.0
"""param1 of DO_CHANGE_SPEED: the speed is a ground speed."""


def speed_item(speed_m_s: float) -> MissionItem:
    """DO_CHANGE_SPEED (MAV_CMD 178) to ``speed_m_s`` ground speed, metres per second.

    param3 = -1 leaves the throttle as it is; param4 = 0 makes the speed absolute.
    """
    return MissionItem(
        Command.DO_CHANGE_SPEED,
        Frame.MISSION,
        param1=SPEED_TYPE_GROUND,
        param2=speed_m_s,
        param3=-1.0,
        param4=0.0,
    )


def home_item(mission: Mission) -> MissionItem:
    """ArduPilot's mission item 0: home, as a NAV_WAYPOINT in frame ``GLOBAL_INT``.

    It carries the AMSL altitude (metres), as ArduPilot's firmware and MAVSDK's ``.plan`` importer
    expect.
    """
    lat, lon = mission.home
    return MissionItem(
        Command.NAV_WAYPOINT, Frame.GLOBAL_INT, deg_e7(lat), deg_e7(lon), mission.home_amsl_m
    )


@dataclass(frozen=True)
class RouteStyle:
    """How a route becomes mission items: its end, its waypoints' radius, the autopilot, the speed.

    The one value that :func:`route_items`,
    :meth:`PlanResult.mission_items <uav_planner.planning.result.PlanResult.mission_items>`,
    :func:`~uav_planner.io.export.write_mission`, :func:`~uav_planner.mavlink.upload.upload_plan`
    and the :class:`~uav_planner.planning.replan.Replanner` take.

    Attributes
    ----------
    final_action
        LAND at the goal, RTL, or LOITER at the goal.
    acceptance_radius_m
        Waypoint acceptance radius (param2 of NAV_WAYPOINT), metres; ``None``: the radius the
        route was smoothed for where there is one (a plan result's), else
        :data:`DEFAULT_ACCEPTANCE_RADIUS_M`.
    flavour
        The autopilot whose conventions shape the items (:attr:`Flavour.conventions
        <uav_planner.mission.Flavour.conventions>`: with ArduPilot, item 0 is home). An upload
        takes the vehicle's own, from its heartbeat, instead.
    speed_m_s
        Ground speed for the route, metres per second: a DO_CHANGE_SPEED after the take-off
        (``None``: the vehicle's own cruise speed).

    Raises
    ------
    OptionsError
        The acceptance radius is not a finite ≥ 0 m, or the speed not a finite > 0 m/s.
    """

    final_action: FinalAction = FinalAction.LAND
    acceptance_radius_m: float | None = None
    flavour: Flavour = DEFAULT_FLAVOUR
    speed_m_s: float | None = None

    def __post_init__(self) -> None:
        r = self.acceptance_radius_m
        if r is not None and not (math.isfinite(r) and r >= 0):
            raise OptionsError(f"acceptance radius must be a finite ≥ 0 m, got {r}")
        v = self.speed_m_s
        if v is not None and not (math.isfinite(v) and v > 0):
            raise OptionsError(f"speed must be a finite > 0 m/s, got {v}")

    def acceptance_radius(self, default_m: float = DEFAULT_ACCEPTANCE_RADIUS_M) -> float:
        """The acceptance radius, metres: :attr:`acceptance_radius_m`, else ``default_m``."""
        return default_m if self.acceptance_radius_m is None else self.acceptance_radius_m


DEFAULT_STYLE = RouteStyle()
"""The style where none is given: land at the goal, the route's acceptance radius (else
:data:`DEFAULT_ACCEPTANCE_RADIUS_M`), :data:`~uav_planner.mission.DEFAULT_FLAVOUR`'s layout, the
vehicle's own speed."""


def route_items(
    waypoints: ArrayLike,
    mission: Mission,
    *,
    style: RouteStyle = DEFAULT_STYLE,
    stops: Sequence[int] = (),
) -> list[MissionItem]:
    """Mission items that fly ``waypoints`` at the mission altitude.

    Parameters
    ----------
    waypoints
        ``(N, 2)`` ``(lat, lon)`` degrees from start to goal, both included.
    mission
        Gives home and the altitude above home.
    style
        The final action, acceptance radius (``None``: :data:`DEFAULT_ACCEPTANCE_RADIUS_M`),
        autopilot and speed (:class:`RouteStyle`).
    stops
        Indices into ``waypoints`` of the waypoints to reach exactly (a :data:`STOP_HOLD_S` hold),
        where turning within the acceptance radius would cut a corner into a zone.

    Returns
    -------
    list of MissionItem
        [home (ArduPilot)], TAKEOFF at home, [DO_CHANGE_SPEED], one WAYPOINT per waypoint after
        the start, final action.

    Raises
    ------
    MissionError
        The mission's altitude or home altitude is not finite (NaN from the API), or a waypoint
        or home is no latitude and longitude.
    """
    wp = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
    alt = float(mission.altitude_m)
    for name, metres in (("altitude", alt), ("home altitude", mission.home_amsl_m)):
        if not math.isfinite(metres):
            raise MissionError(name, f"must be a finite number of metres, got {metres}")
    for k, (lat, lon) in enumerate([mission.home, *wp]):
        if not (abs(lat) <= 90 and abs(lon) <= 180):  # NaN too
            where = "home" if k == 0 else f"waypoint {k - 1}"
            raise MissionError(where, f"({lat:g}, {lon:g}) is not a latitude and longitude")
    rel = Frame.GLOBAL_RELATIVE_ALT_INT
    home_lat, home_lon = deg_e7(mission.home[0]), deg_e7(mission.home[1])
    items: list[MissionItem] = []
    autopilot = style.flavour.conventions
    radius = style.acceptance_radius()
    if autopilot.home_item:
        items.append(home_item(mission))
    items.append(MissionItem(Command.NAV_TAKEOFF, rel, home_lat, home_lon, alt, param4=math.nan))
    if style.speed_m_s is not None:
        items.append(speed_item(style.speed_m_s))
    for k, (lat, lon) in enumerate(wp[1:], 1):
        items.append(
            MissionItem(
                Command.NAV_WAYPOINT,
                rel,
                deg_e7(lat),
                deg_e7(lon),
                alt,
                param1=STOP_HOLD_S if k in stops else 0.0,
                param2=radius,
                param3=0.0,
                param4=math.nan,
            )
        )
    goal_lat, goal_lon = deg_e7(wp[-1, 0]), deg_e7(wp[-1, 1])
    if style.final_action is FinalAction.LAND:
        items.append(MissionItem(Command.NAV_LAND, rel, goal_lat, goal_lon, 0.0, param4=math.nan))
    elif style.final_action is FinalAction.RTL:
        items.append(MissionItem(Command.NAV_RETURN_TO_LAUNCH, Frame.MISSION))
    else:
        items.append(
            MissionItem(
                Command.NAV_LOITER_UNLIM, rel, goal_lat, goal_lon, alt, param4=autopilot.loiter_yaw
            )
        )
    return items


_TAKEOFF_COMMANDS = TAKEOFF_COMMANDS | {24}
"""With NAV_TAKEOFF_LOCAL (24): what ``AP_Mission::is_takeoff_next`` takes for a take-off."""
_NAV_DELAY = 93


def starts_with_takeoff(items: list[MissionItem]) -> bool:
    """Whether the first NAV command after ArduPilot's home item is a take-off.

    As ``AP_Mission::starts_with_takeoff_cmd`` (``is_takeoff_next``), which ArduCopter's AUTO
    needs from the ground: TAKEOFF, TAKEOFF_LOCAL or VTOL_TAKEOFF, NAV_DELAYs before it skipped.
    """
    first_nav = next(
        (it for it in items[1:] if it.command <= NAV_LAST and it.command != _NAV_DELAY), None
    )
    return first_nav is not None and first_nav.command in _TAKEOFF_COMMANDS


def is_home_item(item: MissionItem) -> bool:
    """Whether ``item`` is an ArduPilot home row: a NAV_WAYPOINT at an absolute (AMSL) altitude.

    That is how ArduPilot, Mission Planner and QGroundControl (WPL 110) write item 0, and how
    :func:`home_item` makes it; a route's own first item is a TAKEOFF, or relative to home.
    """
    return item.command == Command.NAV_WAYPOINT and item.frame in (Frame.GLOBAL, Frame.GLOBAL_INT)


def for_flavour(items: list[MissionItem], flavour: Flavour, *, has_home: bool) -> list[MissionItem]:
    """Mission ``items`` in ``flavour``'s layout, whatever layout they came in.

    Parameters
    ----------
    items
        Mission items as a file holds them.
    flavour
        The vehicle's conventions.
    has_home
        Whether ``items[0]`` is a home row (a WPL 110 file's first row, :func:`is_home_item`).

    Returns
    -------
    list of MissionItem
        For ArduPilot, item 0 is home: a list without one gets a home item (at its first
        position, AMSL altitude 0; the vehicle answers item 0 with its own home anyway). PX4 has
        no home item: a leading home row is dropped.
    """
    if not flavour.conventions.home_item:
        return items[1:] if has_home else list(items)
    if has_home or not items:
        return list(items)
    first = next((it for it in items if it.has_position), items[0])
    return [MissionItem(Command.NAV_WAYPOINT, Frame.GLOBAL_INT, first.x, first.y, 0.0), *items]


def fence_items(mission: Mission) -> list[MissionItem]:
    """The geofence as FENCE items.

    One vertex item per polygon vertex (param1 = vertex count), one item per circle (param1 =
    radius, metres).
    """
    items: list[MissionItem] = []

    def polygon(ring: tuple[tuple[float, float], ...], command: Command) -> None:
        for lat, lon in ring:
            items.append(
                MissionItem(
                    command,
                    Frame.GLOBAL,
                    deg_e7(lat),
                    deg_e7(lon),
                    0.0,
                    param1=float(len(ring)),
                    mission_type=MissionType.FENCE,
                )
            )

    for ring in mission.fence:
        polygon(ring, Command.NAV_FENCE_POLYGON_VERTEX_INCLUSION)
    for ring in mission.no_fly:
        polygon(ring, Command.NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
    for circles, command in (
        (mission.fence_circles, Command.NAV_FENCE_CIRCLE_INCLUSION),
        (mission.no_fly_circles, Command.NAV_FENCE_CIRCLE_EXCLUSION),
    ):
        for c in circles:
            items.append(
                MissionItem(
                    command,
                    Frame.GLOBAL,
                    deg_e7(c.center[0]),
                    deg_e7(c.center[1]),
                    0.0,
                    param1=c.radius_m,
                    mission_type=MissionType.FENCE,
                )
            )
    return items


def rally_items(mission: Mission) -> list[MissionItem]:
    """Rally points as RALLY_POINT items (altitude relative to home, metres)."""
    return [
        MissionItem(
            Command.NAV_RALLY_POINT,
            Frame.GLOBAL_RELATIVE_ALT_INT,
            deg_e7(lat),
            deg_e7(lon),
            alt,
            mission_type=MissionType.RALLY,
        )
        for lat, lon, alt in mission.rally
    ]


def wire_items(mission: Mission, flavour: Flavour, *, upload: bool = True) -> list[MissionItem]:
    """``mission``'s entries as the vehicle takes them, in ``flavour``'s layout.

    ArduPilot's item 0 is home (:func:`home_item`), so its sequence numbers are one more than
    the entries' indices; PX4 has no home item. Each DO_JUMP's target (an entry index in
    :attr:`~uav_planner.mission.Mission.entries`) becomes the sequence number of that item, and
    a jump that repeats forever gets the flavour's own count for it: ArduPilot's -1, PX4's
    65535 (PX4 stores the count as a ``uint16``: -1 there is undefined in C++, 0 on an ARM
    board, so the jump would not be taken at all).

    With ``upload`` false the items are for a check of their legs (a file written, not sent):
    an unset altitude is then no error.

    Raises
    ------
    MissionError
        ``upload``, and an item with a position has no altitude (a ``.plan`` item
        QGroundControl computes above terrain, saved without its AMSL height): it cannot be
        uploaded as it is.
    """
    offset = flavour.conventions.first_seq
    items: list[MissionItem] = [home_item(mission)] if offset else []
    for k, entry in enumerate(mission.entries):
        item = entry.item
        if upload and item.has_position and not math.isfinite(item.z):
            where = entry.label or f"item {k}"
            why = (
                "QGroundControl calculates it above terrain (AltitudeMode 3) and the file holds "
                "no AMSL height"
                if entry.altitude_mode == 3
                else "the file gives none (null)"
            )
            raise MissionError(
                where,
                f"its altitude is unset: {why}",
                "open the plan in QGroundControl (with terrain data) and save it again",
            )
        if item.command == Command.DO_JUMP and math.isfinite(item.param1):
            item = replace(item, param1=float(int(item.param1) + offset))
        if repeats_forever(item):
            item = replace(item, param2=flavour.conventions.forever)
        items.append(item)
    return items
