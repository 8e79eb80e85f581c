"""How a fixed wing's or VTOL's firmware runs a mission's items: their order and its flight mode.

:func:`visits` walks an item list as the firmware executes it (:func:`flown_order`: DO_JUMP
repeats and all) and says, for every positioned item the vehicle flies to, whether it flies
there as a fixed wing or as a multicopter, and whether a forward transition starts the way.

The modes, from the firmware's mission code:

- A fixed wing is always in forward flight. A VTOL starts as a multicopter.
- ``NAV_VTOL_TAKEOFF``: a vertical climb where the vehicle is, then a forward transition
  towards the next position (PX4: the take-off's own position, which it then flies to;
  ArduPlane ignores the take-off's position).
- ``NAV_TAKEOFF`` of a VTOL: PX4 climbs as a multicopter (and stays one); ArduPlane takes it
  for a VTOL take-off (``QuadPlane::is_vtol_takeoff``, unless Q_OPTIONS allows a fixed-wing
  take-off).
- ``DO_VTOL_TRANSITION`` param1 4 (MAV_VTOL_STATE_FW): a forward transition at the last
  position, towards the next; 3 (MAV_VTOL_STATE_MC): multicopter from there on.
- ``NAV_VTOL_LAND``: flown to as the vehicle flies then (in forward flight it back-transitions
  on the way and descends vertically); a VTOL's ``NAV_LAND``: likewise (PX4 turns one in forward
  flight into a VTOL landing, NAV_FORCE_VT; ArduPlane's ``QuadPlane::is_vtol_land``, unless
  Q_OPTIONS allows a fixed-wing landing). A VTOL is a multicopter after either. Only a plane
  lands down a glide slope.

References
----------
ArduPilot ``AP_Mission.cpp`` (DO_JUMP counts, -1 forever), ArduPlane ``commands_logic.cpp``
(``do_takeoff``, ``do_vtol_takeoff``, DO_VTOL_TRANSITION in AUTO); PX4 ``mission.cpp`` and the
VTOL mission mode docs (transition heading towards the next waypoint).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from .autopilots import PX4_MOST_REPEATS
from .mission import MissionItem
from .vehicle import Airframe, Firmware, VehicleKind
from .vocabulary import Command

NAV_LAND = int(Command.NAV_LAND)
NAV_TAKEOFF = int(Command.NAV_TAKEOFF)
NAV_VTOL_TAKEOFF = int(Command.NAV_VTOL_TAKEOFF)
NAV_VTOL_LAND = 85
"""MAV_CMD_NAV_VTOL_LAND."""
DO_LAND_START = 189
"""MAV_CMD_DO_LAND_START: the landing sequence starts after it."""
DO_VTOL_TRANSITION = 3000
"""MAV_CMD_DO_VTOL_TRANSITION (param1: 3 multicopter, 4 fixed wing)."""
VTOL_STATE_MC, VTOL_STATE_FW = 3, 4
"""MAV_VTOL_STATE_MC and MAV_VTOL_STATE_FW."""

MOST_REPEATS_FLOWN = 2
"""Repeats of a jump that :func:`flown_order` walks: the second pass enters the loop from the
jump's back edge as every later one does, so more add no new track."""


def flown_order(items: Sequence[MissionItem], most_repeats: int = MOST_REPEATS_FLOWN) -> list[int]:
    """The indices of ``items`` in the order the firmware runs them, DO_JUMPs followed.

    A DO_JUMP (``param1``: the 0-based index of its target in ``items``, ``param2``: repeats)
    jumps back ``min(repeats, most_repeats)`` times, then lets the mission go on; one that
    repeats forever (-1, PX4's 65535) ends the order after ``most_repeats`` jumps. Each jump
    counts its own repeats, never reset (ArduPilot's jump tracking, PX4's per-item count). The
    order ends at a RETURN_TO_LAUNCH (included).
    """
    n = len(items)
    left: dict[int, int] = {}
    out: list[int] = []
    i = 0
    budget = (most_repeats + 1) * (n + 1) ** 2  # nested loops stay finite
    while 0 <= i < n and budget > 0:
        budget -= 1
        it = items[i]
        out.append(i)
        if it.command == Command.NAV_RETURN_TO_LAUNCH:
            break
        if it.command == Command.DO_JUMP:
            target = it.param1
            if target == target and target == int(target) and 0 <= int(target) < n:
                forever = it.param2 == -1 or it.param2 >= PX4_MOST_REPEATS
                count = most_repeats if forever else max(int(it.param2), 0)
                left.setdefault(i, min(count, most_repeats))
                if left[i] > 0:
                    left[i] -= 1
                    i = int(target)
                    continue
                if forever:
                    break
        i += 1
    return out


@dataclass(frozen=True)
class Visit:
    """One positioned item the vehicle flies to (or home, for an RTL), in flying order.

    Attributes
    ----------
    seq
        Index of the item in the list (the RETURN_TO_LAUNCH's for the way home).
    fixed_wing
        Whether it is flown to in forward flight (Dubins-shaped, turn anticipation) rather than
        as a multicopter (straight lines).
    transition
        Whether a forward transition starts the way: from the last position, straight towards
        this one, over :attr:`~uav_planner.vehicle.Airframe.transition_distance_m`.
    takeoff
        Index of a fixed-wing take-off whose climb-out starts the way (ArduPlane's NAV_TAKEOFF,
        climbed where the vehicle is), else ``None``.
    home
        Whether it is the way home of a RETURN_TO_LAUNCH.
    """

    seq: int
    fixed_wing: bool
    transition: bool = False
    takeoff: int | None = None
    home: bool = False


def visits(
    items: Sequence[MissionItem], airframe: Airframe, order: Sequence[int] | None = None
) -> list[Visit]:
    """Every position flown to, in ``order`` (default :func:`flown_order`), with its flight mode.

    The module's text gives the rules. A multicopter's or rover's visits are all
    ``fixed_wing=False``. Take-offs the firmware climbs in place (ArduPlane's, whatever their
    position) are no visits; PX4 flies to a take-off's position.
    """
    if order is None:
        order = flown_order(items)
    vtol = airframe.kind is VehicleKind.VTOL
    plane = airframe.kind is VehicleKind.FIXED_WING
    px4 = airframe.firmware is Firmware.PX4
    fw = plane
    transition = False
    takeoff: int | None = None
    out: list[Visit] = []
    for i in order:
        it = items[i]
        cmd = int(it.command)
        if cmd == DO_VTOL_TRANSITION and vtol:
            state = int(it.param1) if it.param1 == it.param1 else 0
            if state == VTOL_STATE_FW and not fw:
                fw, transition = True, True
            elif state == VTOL_STATE_MC:
                fw, transition = False, False
            continue
        if cmd == Command.NAV_RETURN_TO_LAUNCH:
            out.append(Visit(i, fw, transition, takeoff, home=True))
            break
        if vtol and (cmd == NAV_VTOL_TAKEOFF or (cmd == NAV_TAKEOFF and not px4)):
            fw, transition = True, True
            if px4 and it.has_position:
                out.append(Visit(i, True, True))
                transition = False
            continue
        if cmd == NAV_TAKEOFF and (plane or vtol):  # PX4 lifts a VTOL off as a multicopter
            if px4 and it.has_position:
                out.append(Visit(i, fw, takeoff=i if plane else None))
            elif plane:
                takeoff = i
            continue
        if not it.has_position:
            continue
        out.append(Visit(i, fw, transition, takeoff))
        transition, takeoff = False, None
        if cmd in (NAV_LAND, NAV_VTOL_LAND) and vtol:
            fw = False
    return out


def fixed_wing_landing(visit: Visit, items: Sequence[MissionItem], airframe: Airframe) -> bool:
    """Whether ``visit`` is a landing flown down a glide slope.

    That is a plane's NAV_LAND: both firmwares land a VTOL vertically (the module's text).
    """
    if visit.home or not visit.fixed_wing or int(items[visit.seq].command) != NAV_LAND:
        return False
    return airframe.kind is VehicleKind.FIXED_WING
