"""Each autopilot's conventions: item layout, storage, read-back and what a failed upload leaves.

One :class:`Conventions` per autopilot (:func:`conventions`, or
:attr:`Flavour.conventions <uav_planner.mission.Flavour.conventions>`): callers ask it instead of
branching on the flavour.

Read from ArduPilot's ``libraries/AC_Fence/AC_PolyFence_loader.cpp``,
``libraries/AP_Mission/AP_Mission.cpp`` and ``libraries/GCS_MAVLink/MissionItemProtocol*.cpp``
(Copter 4.5/4.6, SITL) and PX4's ``src/modules/mavlink/mavlink_mission.cpp`` with
``src/lib/dataman/dataman.h`` (``MAX_COUNT``: ``DM_KEY_WAYPOINTS_OFFBOARD_0_MAX``,
``DM_KEY_FENCE_POINTS_MAX``, ``DM_KEY_SAFE_POINTS_MAX``). A real board may hold more or less
(ArduPilot's fence can live on the SD card, ``FENCE`` storage differs by board), so a ground
station treats the storage as the likely limits, and the vehicle's own answer
(MAV_MISSION_NO_SPACE, or a STATUSTEXT) as the truth.

The simulated vehicle's personalities (:mod:`uav_planner.sim.personalities`) take only the storage
facts from here (:data:`ARDUPILOT_SITL`, :data:`PX4_SITL`, :func:`stored_as_received`), never the
read-back rules (:class:`Readback`): they store items by their own rules, so that the simulator
keeps testing the read-back comparison.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

from .mission import Flavour, MissionItem
from .vocabulary import (
    CIRCLE_FENCE_COMMANDS,
    POLYGON_FENCE_COMMANDS,
    Autopilot,
    Command,
    MissionType,
)

_FENCE_HEADER_BYTES = 4
"""The format header of ArduPilot's fence storage."""


@dataclass(frozen=True)
class Storage:
    """How many items of each mission type an autopilot holds.

    Attributes
    ----------
    mission, fence, rally
        Most items per upload (a larger MISSION_COUNT gets MAV_MISSION_NO_SPACE).
    fence_bytes
        ArduPilot only: the bytes of fence storage, which a fence must fit as
        ``AC_PolyFence_loader::fence_storage_space_required`` counts them
        (:func:`fence_storage_bytes`); ``max_items`` is this over 8. None where only items count.
    """

    mission: int
    fence: int
    rally: int
    fence_bytes: int | None = None

    def items(self, mission_type: int) -> int:
        """The most items of ``mission_type`` (mission, fence or rally)."""
        if mission_type == MissionType.FENCE:
            return self.fence
        if mission_type == MissionType.RALLY:
            return self.rally
        return self.mission

    def fence_room(self, fence: Sequence[MissionItem]) -> str | None:
        """Why ``fence`` does not fit, with the numbers; None when it fits."""
        if len(fence) > self.fence:
            return f"{len(fence)} fence items, more than the {self.fence} it stores"
        if self.fence_bytes is not None:
            need = fence_storage_bytes(fence)
            if need > self.fence_bytes:
                return (
                    f"{len(fence)} fence items need {need} bytes of fence storage, more than "
                    f"its {self.fence_bytes}"
                )
        return None


ARDUPILOT_SITL = Storage(mission=1306, fence=70, rally=46, fence_bytes=560)
"""ArduCopter SITL: about 70 fence items (560 bytes of fence storage, 8 per item), 46 rally points."""

PX4_SITL = Storage(mission=2000, fence=64, rally=32)
"""PX4 (not memory constrained): 2000 mission items, 64 fence vertices, 32 safe (rally) points."""


PX4_MOST_REPEATS = 65535
"""The largest DO_JUMP repeat count PX4 stores (a ``uint16``): its "forever"."""

ParamKinds = tuple[str | None, str | None, str | None, str | None]
"""How each of an item's param1..4 comes back from a vehicle: ``"float"`` (float32),
``"whole"`` (truncated to an integer), ``"sign"`` (its sign, ±1), ``"yaw"`` (modulo 360°) or
``None`` (not kept)."""

ALL_FLOAT: ParamKinds = ("float", "float", "float", "float")
"""The parameters of a command an autopilot keeps as they are (to float32)."""


@dataclass(frozen=True)
class Readback:
    """What an autopilot answers when its items are read back: the read-back's tolerances.

    Attributes
    ----------
    altitude_cm
        Whether a mission item's ``z`` comes back truncated to whole centimetres (ArduPilot's
        ``Location`` keeps the altitude as an int32 of cm).
    rally_altitude_tol_m
        How far a rally point's altitude may come back from the one sent, metres (exclusive):
        ArduPilot's ``RallyLocation`` keeps whole metres.
    params
        Per command, how each of param1..4 comes back (:data:`ParamKinds`); a command not named
        comes back :data:`ALL_FLOAT`.
    keeps_frame
        Whether an item without a location comes back with the frame, x and y it was sent with
        (ArduPilot answers its own).
    keeps_autocontinue
        Whether ``autocontinue`` comes back as sent (ArduPilot answers 1 for every item).
    """

    altitude_cm: bool
    rally_altitude_tol_m: float
    params: Mapping[int, ParamKinds]
    keeps_frame: bool
    keeps_autocontinue: bool

    def param_kinds(self, command: int) -> ParamKinds:
        """How param1..4 of a ``command`` item come back."""
        return self.params.get(command, ALL_FLOAT)


@dataclass(frozen=True)
class Conventions:
    """One autopilot's conventions, as its firmware keeps them.

    Attributes
    ----------
    flavour
        The autopilot it is about.
    autopilot
        The MAV_AUTOPILOT its heartbeat sends (and a ``.plan``'s ``firmwareType``).
    vehicle
        How messages name one of its vehicles (``"an ArduPilot vehicle"``).
    home_item
        Whether mission item 0 is home (ArduPilot), so that the route starts at sequence 1.
    takeoff_in_place
        Whether a take-off climbs where the vehicle is, whatever its latitude and longitude
        (ArduPilot's ``do_takeoff`` and ``do_vtol_takeoff``); PX4 flies on to its position.
    forever
        The DO_JUMP repeat count (param2) that repeats forever: -1 for ArduPilot, PX4's largest
        (:data:`PX4_MOST_REPEATS`).
    loiter_yaw
        The param4 (yaw, degrees) of the final LOITER_UNLIM: NaN (keep the heading) where the
        autopilot takes it, 0 for ArduPilot, which refuses NaN there
        (``AP_Mission::sanity_check_params``).
    needs_takeoff
        Whether AUTO from the ground needs a TAKEOFF as the first NAV item (ArduCopter's
        "Auto: Missing Takeoff Cmd").
    refuses_unasked_item
        Whether an item it did not ask for (a duplicate, or a resend that crossed its request)
        gets MISSION_ACK INVALID_SEQUENCE while the upload goes on (ArduPilot's
        ``MissionItemProtocol::handle_mission_item``), rather than ending it.
    storage
        The items it likely stores (its SITL's).
    stored_as_received_types
        The mission types an upload overwrites item by item as they arrive
        (:meth:`stored_as_received`).
    readback
        What reading its items back gives (:class:`Readback`).
    """

    flavour: Flavour
    autopilot: Autopilot
    vehicle: str
    home_item: bool
    takeoff_in_place: bool
    forever: float
    loiter_yaw: float
    needs_takeoff: bool
    refuses_unasked_item: bool
    storage: Storage
    stored_as_received_types: frozenset[int]
    readback: Readback

    @property
    def first_seq(self) -> int:
        """The sequence number of the first item after home: 1 with a home item, else 0."""
        return 1 if self.home_item else 0

    def stored_as_received(self, mission_type: int) -> bool:
        """Whether an upload of ``mission_type`` overwrites the vehicle's items as each arrives.

        This is what the vehicle holds after a failed upload: with True, the first items new
        and the rest from before; with False, its previous items unchanged. ArduPilot's
        missions and rally points do: ``MissionItemProtocol::handle_mission_count`` cuts the
        stored list to the new count (``AP_Mission::truncate``, ``AP_Rally::truncate``), and
        ``handle_mission_item`` writes each accepted item straight to storage
        (``AP_Mission::replace_cmd`` / ``add_cmd``). Its fence is gathered in memory and written
        when the last item has come (``MissionItemProtocol_Fence::complete``). PX4 writes every
        mission type to the storage slot not in use (``_transfer_dataman_id`` in
        ``mavlink_mission.cpp``) and switches to it only once the last item is in.
        """
        return mission_type in self.stored_as_received_types


_AP_KEPT: Mapping[int, ParamKinds] = MappingProxyType(
    {
        Command.NAV_WAYPOINT: ("whole", None, None, None),
        Command.NAV_TAKEOFF: ("whole", None, None, None),
        Command.NAV_LAND: ("whole", None, None, "sign"),
        Command.NAV_LOITER_UNLIM: (None, None, "whole", None),
        Command.NAV_RETURN_TO_LAUNCH: (None, None, None, None),
        Command.DO_CHANGE_SPEED: ("whole", "float", "whole", None),
    }
)
"""ArduPilot (Copter): which of param1..4 each command keeps, and how
(``AP_Mission::mission_cmd_to_mavlink_int``)."""

_PX4_KEPT: Mapping[int, ParamKinds] = MappingProxyType(
    {
        command: ("float", "float", "float", "yaw")
        for command in (
            Command.NAV_WAYPOINT,
            Command.NAV_TAKEOFF,
            Command.NAV_LAND,
            Command.NAV_LOITER_UNLIM,
        )
    }
)
"""PX4 keeps every parameter, the yaw of its NAV items modulo 360° (``mavlink_mission.cpp``)."""

ARDUPILOT = Conventions(
    flavour=Flavour.ARDUPILOT,
    autopilot=Autopilot.ARDUPILOTMEGA,
    vehicle="an ArduPilot vehicle",
    home_item=True,
    takeoff_in_place=True,
    forever=-1.0,
    loiter_yaw=0.0,
    needs_takeoff=True,
    refuses_unasked_item=True,
    storage=ARDUPILOT_SITL,
    stored_as_received_types=frozenset({MissionType.MISSION, MissionType.RALLY}),
    readback=Readback(
        altitude_cm=True,
        rally_altitude_tol_m=1.0,
        params=_AP_KEPT,
        keeps_frame=False,
        keeps_autocontinue=False,
    ),
)
"""ArduPilot's conventions (Copter 4.5/4.6)."""

PX4 = Conventions(
    flavour=Flavour.PX4,
    autopilot=Autopilot.PX4,
    vehicle="a PX4 vehicle",
    home_item=False,
    takeoff_in_place=False,
    forever=float(PX4_MOST_REPEATS),
    loiter_yaw=math.nan,
    needs_takeoff=False,
    refuses_unasked_item=False,
    storage=PX4_SITL,
    stored_as_received_types=frozenset(),
    readback=Readback(
        altitude_cm=False,
        rally_altitude_tol_m=1e-3,
        params=_PX4_KEPT,
        keeps_frame=True,
        keeps_autocontinue=True,
    ),
)
"""PX4's conventions."""

_BY_FLAVOUR = {Flavour.ARDUPILOT: ARDUPILOT, Flavour.PX4: PX4}


def conventions(flavour: Flavour) -> Conventions:
    """The conventions of ``flavour``'s autopilot (also :attr:`Flavour.conventions`)."""
    return _BY_FLAVOUR[flavour]


def firmware_conventions(firmware_type: int | None) -> Conventions:
    """The conventions a mission made for ``firmware_type`` (a MAV_AUTOPILOT) flies by.

    PX4's for PX4; ArduPilot's for any other firmware or none (a file that names none climbs
    in place, as most autopilots take off). A heartbeat's autopilot maps the other way
    (:meth:`Flavour.of_autopilot <uav_planner.mission.Flavour.of_autopilot>`).
    """
    return PX4 if firmware_type == Autopilot.PX4 else ARDUPILOT


def storage(flavour: Flavour) -> Storage:
    """The storage a vehicle of ``flavour`` likely has (its SITL's)."""
    return conventions(flavour).storage


def stored_as_received(flavour: Flavour, mission_type: int) -> bool:
    """Whether an upload of ``mission_type`` to ``flavour`` overwrites items as they arrive.

    As :meth:`Conventions.stored_as_received`; the simulated vehicles' storage rule.
    """
    return conventions(flavour).stored_as_received(mission_type)


def fence_storage_bytes(fence: Sequence[MissionItem]) -> int:
    """The bytes ArduPilot's fence storage needs for ``fence`` items.

    As ``AC_PolyFence_loader::fence_storage_space_required``: a 4-byte header, then per polygon
    one type byte, one count byte and 8 bytes per vertex; per circle 1 + 12 bytes; per return
    point 1 + 8 bytes. A polygon is the run of ``param1`` vertex items that starts it.
    """
    need = _FENCE_HEADER_BYTES
    k = 0
    while k < len(fence):
        item = fence[k]
        if item.command in POLYGON_FENCE_COMMANDS:
            n = max(1, int(item.param1)) if math.isfinite(item.param1) else 1
            need += 2 + 8 * n
            k += n
            continue
        if item.command in CIRCLE_FENCE_COMMANDS:
            need += 13
        elif item.command == Command.NAV_FENCE_RETURN_POINT:
            need += 9
        k += 1
    return need
