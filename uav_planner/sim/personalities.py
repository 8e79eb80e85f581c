"""How a simulated autopilot stores, refuses and answers mission items: ArduPilot's or PX4's way.

Each rule is read from the autopilot's own source (REFERENCE.md §3 and §7):

ArduPilot (``AP_Mission.cpp``, ``MissionItemProtocol*.cpp``, ``AC_PolyFence_loader.cpp``,
``ArduCopter/mode_auto.cpp``)
    asks for upload items with MISSION_REQUEST; mission item 0 is home (whatever is sent there,
    reading it gives the vehicle's home: WAYPOINT, frame 0, AMSL altitude); a location keeps its
    altitude in whole centimetres (truncated) and a flag for relative or terrain, so frames 0/2/5
    read back as 0, 3/6 as 3 and 10/11 as 10; a Copter WAYPOINT keeps only param1 (whole seconds),
    TAKEOFF only param1, LAND param1 and the sign of param4 (read back as ±1); NaN is refused
    except in param4 of WAYPOINT, LAND and TAKEOFF; autocontinue always reads 1. A fence is
    validated when its last item arrives (vertex counts, radii, storage size), each refusal
    told in a STATUSTEXT, and reads back with frame 0 and z 0. Rally altitudes are whole metres.
    AUTO (MISSION_START) while armed and landed is refused with "Auto: Missing Takeoff Cmd" when
    the first NAV command after home is not a take-off. A DO_JUMP (``AP_Mission::get_next_cmd``)
    jumps to its target (a sequence number; 0 or past the end ends the mission) while it has
    jumped fewer times than its repeat count (an ``int16``; -1 repeats forever), at most 64
    jumps in a row, the counts of 100 jumps kept. Uploads are not atomic
    (``MissionItemProtocol::handle_mission_count`` / ``handle_mission_item``): a mission or rally
    upload cuts the stored list to the new count and writes each item as it arrives, so one that
    ends early leaves the first items new and the rest from before (the fence is written only
    once whole). An item with the wrong seq gets MISSION_ACK INVALID_SEQUENCE and the upload goes
    on; a ground station's MISSION_ACK does not end it; 8 s without an item ends it ("Mission
    upload timeout", ACK OPERATION_CANCELLED); meanwhile downloads are DENIED and a clear is an
    ERROR.
PX4 (``mavlink_mission.cpp``, ``MissionFeasibility/FeasibilityChecker.cpp``, ``geofence.cpp``)
    asks with MISSION_REQUEST_INT; there is no home item; frames are kept as sent (no terrain
    frames); yaw (param4) is kept as an angle in [0, 360). After each mission or fence upload
    the mission feasibility checks run (take-off first and high enough, ``MIS_DIST_1WP``,
    ``MIS_DIST_WPS``, the 0.05 m gate, every waypoint inside the geofence; legs are not checked,
    PX4 #22255) and a failure is told in a STATUSTEXT; the mission is then refused at
    MISSION_START. A DO_JUMP (``MissionBase::getNonJumpItem``) jumps while its count is below
    its repeat count, a ``uint16`` with no "forever" (65535 is the most; -1 reads as 65535 on
    SITL's x86-64, where the float converts through an ``int``); a target outside the mission
    ends it; after 10 jumps in a row the last jump is taken as an item. Uploads are atomic:
    items go to the storage slot not in use
    (``_transfer_dataman_id``), switched to only when the last one is in, so a failed upload
    leaves the old items; a fence whose polygon vertex counts disagree with its vertices is
    refused with MISSION_ACK ERROR. An item with the wrong seq is ignored; OPERATION_CANCELLED
    from the ground station ends the upload; 5 s without a message ends it ("Operation
    timeout"). While an upload runs, downloads and clears are ignored with a STATUSTEXT.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from ..autopilots import (
    ARDUPILOT_SITL,
    PX4_SITL,
    Storage,
    fence_storage_bytes,
    stored_as_received,
)
from ..errors import MissionError
from ..geometry.frames import LocalFrame
from ..geometry.safety import fence_zones
from ..items import starts_with_takeoff
from ..mavlink.wire import mavlink
from ..mission import Flavour, MissionItem, deg_e7
from ..vocabulary import (
    CIRCLE_FENCE_COMMANDS,
    FENCE_COMMANDS,
    GLOBAL_FRAMES,
    LOCATION_COMMANDS,
    POLYGON_FENCE_COMMANDS,
    POSITION_COMMANDS,
    Command,
    Frame,
    MissionType,
)

_ACCEPTED = mavlink.MAV_MISSION_ACCEPTED
_AP_NAN_PARAMS: dict[int, tuple[int, ...]] = {
    Command.NAV_WAYPOINT: (3,),
    Command.NAV_LAND: (3,),
    Command.NAV_TAKEOFF: (3,),
    mavlink.MAV_CMD_NAV_VTOL_TAKEOFF: (3,),
    mavlink.MAV_CMD_NAV_VTOL_LAND: (2, 3),
}
"""The params (0-based) ArduPilot takes as NaN, by command (``sanity_check_params``)."""
_ABSOLUTE = frozenset({Frame.GLOBAL, Frame.GLOBAL_INT, Frame.MISSION})
_RELATIVE = frozenset({Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_RELATIVE_ALT_INT})
_TERRAIN = frozenset({Frame.GLOBAL_TERRAIN_ALT, Frame.GLOBAL_TERRAIN_ALT_INT})
_FENCE_FRAMES = (_ABSOLUTE | _RELATIVE) - {Frame.MISSION}
_YAW_COMMANDS = frozenset(POSITION_COMMANDS)
"""PX4 keeps param4 of these as a yaw angle."""
_CONDITION_GATE = 4501
_RALLY = Command.NAV_RALLY_POINT
# AC_PolyFenceType: the numbers ArduPilot's messages name.
_AP_FENCE_TYPE: dict[int, int] = {
    Command.NAV_FENCE_POLYGON_VERTEX_INCLUSION: 98,
    Command.NAV_FENCE_POLYGON_VERTEX_EXCLUSION: 97,
    Command.NAV_FENCE_CIRCLE_EXCLUSION: 93,
    Command.NAV_FENCE_CIRCLE_INCLUSION: 92,
    Command.NAV_FENCE_RETURN_POINT: 95,
}


@dataclass(frozen=True)
class Completion:
    """The vehicle's answer to a step of a transfer: the last item of an upload, a busy request.

    Attributes
    ----------
    result
        The MAV_MISSION_RESULT of the MISSION_ACK it sends; None: it sends none.
    texts
        STATUSTEXTs the vehicle sends with it, in order.
    """

    result: int | None
    texts: tuple[str, ...] = ()


def _f32(value: float) -> float:
    return float(np.float32(value))


def _trunc(value: float) -> float:
    """A float stored in an integer field, as C truncates it (NaN: 0)."""
    return float(math.trunc(value)) if math.isfinite(value) else 0.0


class Personality:
    """The rules both autopilots share; :class:`ArduPilot` and :class:`PX4` add their own.

    Parameters
    ----------
    home
        The vehicle's home ``(lat, lon, amsl)``: degrees, degrees, metres.
    storage
        Items per mission type (default: the flavour's, :mod:`uav_planner.autopilots`).
    """

    flavour: Flavour
    legacy_requests: bool
    """Whether upload items are asked for with the deprecated MISSION_REQUEST."""
    mission_frames: frozenset[int]
    upload_timeout_s: float
    """Seconds without a new item after which the vehicle abandons an upload."""
    nacks_wrong_seq: bool
    """Whether an item with the wrong seq gets MISSION_ACK INVALID_SEQUENCE (else it is ignored);
    the upload goes on either way."""
    honours_cancel: bool
    """Whether the ground station's MISSION_ACK OPERATION_CANCELLED ends its upload."""
    one_transfer: bool
    """Whether an upload makes the vehicle busy for every mission type, not only its own."""

    def __init__(self, home: tuple[float, float, float], storage: Storage) -> None:
        self.home = home
        self.storage = storage
        self.frame = LocalFrame(home[0], home[1], home[2])

    def capacity(self, mission_type: int) -> int:
        """Most items of ``mission_type`` one upload may hold."""
        return self.storage.items(mission_type)

    def no_space(self, mission_type: int, count: int) -> tuple[str, ...]:
        """The STATUSTEXTs with a MAV_MISSION_NO_SPACE answer to a MISSION_COUNT of ``count``."""
        return ()

    def stores_as_received(self, mission_type: int) -> bool:
        """Whether an upload of ``mission_type`` overwrites the stored items as they arrive."""
        return stored_as_received(self.flavour, mission_type)

    def abandoned(self, mission_type: int) -> Completion:
        """What the vehicle sends when it gives up an upload of ``mission_type`` (timeout)."""
        return Completion(None)

    def busy(self, message: str) -> Completion:
        """The answer to ``message`` when it comes during an upload.

        ``message`` is the type of a download request (MISSION_REQUEST_LIST, MISSION_REQUEST_INT)
        or MISSION_CLEAR_ALL.
        """
        return Completion(None)

    # -- one item as it arrives ------------------------------------------------------------

    def check(self, item: MissionItem, mt: int) -> int:
        """The MAV_MISSION_RESULT of converting ``item`` of mission type ``mt`` as it arrives."""
        if mt == MissionType.MISSION:
            frames = self.mission_frames
            ok = item.command not in FENCE_COMMANDS | {_RALLY}
        elif mt == MissionType.FENCE:
            frames, ok = _FENCE_FRAMES, item.command in FENCE_COMMANDS
        else:
            frames, ok = _FENCE_FRAMES, item.command == _RALLY
        if not ok or item.command not in mavlink.enums["MAV_CMD"]:
            return mavlink.MAV_MISSION_UNSUPPORTED
        if item.frame not in frames:
            return mavlink.MAV_MISSION_UNSUPPORTED_FRAME
        positional = item.command in POSITION_COMMANDS or mt != MissionType.MISSION
        if positional and item.frame in GLOBAL_FRAMES:
            if abs(item.x) > 900_000_000:
                return mavlink.MAV_MISSION_INVALID_PARAM5_X
            if abs(item.y) > 1_800_000_000:
                return mavlink.MAV_MISSION_INVALID_PARAM6_Y
        if positional and not math.isfinite(item.z):
            return mavlink.MAV_MISSION_INVALID_PARAM7
        if item.command == Command.NAV_WAYPOINT:
            if not item.param1 >= 0:
                return mavlink.MAV_MISSION_INVALID_PARAM1
            if item.param2 < 0:
                return mavlink.MAV_MISSION_INVALID_PARAM2
        return _ACCEPTED

    def store(self, item: MissionItem, mt: int) -> MissionItem:
        """``item`` as the autopilot keeps it, which is what reading it back gives."""
        return item

    # -- a whole upload --------------------------------------------------------------------

    def complete(self, items: Sequence[MissionItem], mt: int) -> Completion:
        """The answer when the last item of an upload of ``mt`` arrives."""
        return Completion(_ACCEPTED)

    def read(self, stored: Sequence[MissionItem], seq: int, mt: int) -> MissionItem:
        """Item ``seq`` of ``mt`` as a download returns it."""
        return stored[seq]

    def first_seq(self, mission: Sequence[MissionItem]) -> int:
        """The first mission item flown."""
        return 0

    # -- flying ----------------------------------------------------------------------------

    most_jumps_in_a_row: int
    """DO_JUMPs followed in a row, looking for the next item, before the autopilot gives up."""
    takeoff_flies_to_position: bool
    """Whether a TAKEOFF or VTOL_TAKEOFF flies to its latitude and longitude (else it climbs
    where the vehicle stands)."""

    def jump_repeats(self, item: MissionItem) -> int | None:
        """How many times a DO_JUMP jumps, as the autopilot stores its count; None: forever."""
        raise NotImplementedError

    def jump_target(self, item: MissionItem, count: int) -> int | None:
        """The sequence number a DO_JUMP lands on, or None where the autopilot ends the mission."""
        raise NotImplementedError

    def next_item(
        self, mission: Sequence[MissionItem], seq: int, runs: dict[int, int]
    ) -> int | None:
        """The item flown next from ``seq`` on, following DO_JUMPs (None: the mission ends).

        ``runs`` counts each jump's jumps so far (by sequence number); it is updated for the
        jumps taken.
        """
        for _ in range(self.most_jumps_in_a_row):
            if not 0 <= seq < len(mission):
                return None
            item = mission[seq]
            if item.command != Command.DO_JUMP:
                return seq
            target = self.jump_target(item, len(mission))
            if target is None:
                return None
            repeats = self.jump_repeats(item)
            if repeats is None:
                seq = target
            elif self._jumps_left(runs, seq, repeats):
                runs[seq] = runs.get(seq, 0) + 1
                seq = target
            else:
                seq += 1
        return self._after_jumps(mission, seq)

    def _jumps_left(self, runs: dict[int, int], seq: int, repeats: int) -> bool:
        return runs.get(seq, 0) < repeats

    def _after_jumps(self, mission: Sequence[MissionItem], seq: int) -> int | None:
        """The item after :attr:`most_jumps_in_a_row` jumps in a row, or None.

        ArduPilot takes it unless it is one more jump, which ends the mission.
        """
        ok = 0 <= seq < len(mission) and mission[seq].command != Command.DO_JUMP
        return seq if ok else None

    def feasibility(
        self, mission: Sequence[MissionItem], fence: Sequence[MissionItem]
    ) -> tuple[str, ...]:
        """Messages of a mission check run after an upload; empty when the mission may fly."""
        return ()

    def start_refusal(
        self, mission: Sequence[MissionItem], fence: Sequence[MissionItem], *, landed: bool
    ) -> tuple[int, str] | None:
        """``(MAV_RESULT, STATUSTEXT)`` refusing MISSION_START (armed), or None to start."""
        return None

    def _geo(self, x: int, y: int) -> tuple[float, float]:
        return self.frame.point_to_local((x / 1e7, y / 1e7))


class ArduPilot(Personality):
    """ArduCopter's conventions (module docstring)."""

    flavour = Flavour.ARDUPILOT
    legacy_requests = True
    mission_frames = _ABSOLUTE | _RELATIVE | _TERRAIN
    upload_timeout_s = 8.0  # MissionItemProtocol::upload_timeout_ms
    nacks_wrong_seq = True
    honours_cancel = False  # the ground station's MISSION_ACK is not used
    one_transfer = False  # one MissionItemProtocol object per mission type

    def no_space(self, mission_type: int, count: int) -> tuple[str, ...]:
        """ArduPilot names its limit: "Only N items are supported"."""
        return (f"Only {self.capacity(mission_type)} items are supported",)

    def abandoned(self, mission_type: int) -> Completion:
        """``MissionItemProtocol::update``: "Mission upload timeout", ACK OPERATION_CANCELLED."""
        names: dict[int, str] = {MissionType.FENCE: "Fence", MissionType.RALLY: "Rally"}
        what = names.get(mission_type, "Mission")
        return Completion(mavlink.MAV_MISSION_OPERATION_CANCELLED, (f"{what} upload timeout",))

    def busy(self, message: str) -> Completion:
        """A download is DENIED while receiving; a clear fails (MAV_MISSION_ERROR)."""
        clearing = message == "MISSION_CLEAR_ALL"
        return Completion(mavlink.MAV_MISSION_ERROR if clearing else mavlink.MAV_MISSION_DENIED)

    def check(self, item: MissionItem, mt: int) -> int:
        """The shared checks, then ``AP_Mission::sanity_check_params`` (NaN) and the cm range."""
        result = super().check(item, mt)
        if result != _ACCEPTED or mt != MissionType.MISSION:
            return result
        # AP_Mission::sanity_check_params: NaN only in param4 of a few NAV commands (and in
        # param3 of VTOL_LAND); infinity nowhere.
        nan_ok = _AP_NAN_PARAMS.get(item.command, ())
        params = (item.param1, item.param2, item.param3, item.param4)
        for k, value in enumerate(params):
            if math.isinf(value) or (math.isnan(value) and k not in nan_ok):
                return mavlink.MAV_MISSION_INVALID_PARAM1 + k
        if item.command in LOCATION_COMMANDS and abs(item.z * 100) >= 2**31:
            return mavlink.MAV_MISSION_INVALID_PARAM7
        return _ACCEPTED

    def store(self, item: MissionItem, mt: int) -> MissionItem:
        """As ArduPilot keeps it: frames, centimetres, the parameters the command keeps."""
        if mt == MissionType.FENCE:
            radius = item.command in CIRCLE_FENCE_COMMANDS
            p1 = _f32(item.param1) if radius else _trunc(item.param1)
            return MissionItem(item.command, Frame.GLOBAL, item.x, item.y, 0.0, p1, mission_type=mt)
        if mt == MissionType.RALLY:
            frame = Frame.GLOBAL if item.frame in _ABSOLUTE else Frame.GLOBAL_RELATIVE_ALT
            return MissionItem(item.command, frame, item.x, item.y, _trunc(item.z), mission_type=mt)
        return self._store_mission(item)

    def _store_mission(self, item: MissionItem) -> MissionItem:
        cmd = item.command
        if cmd in LOCATION_COMMANDS:
            cm = math.trunc(float(np.float32(item.z) * np.float32(100.0)))
            frame = (
                Frame.GLOBAL_TERRAIN_ALT
                if item.frame in _TERRAIN
                else Frame.GLOBAL_RELATIVE_ALT
                if item.frame in _RELATIVE
                else Frame.GLOBAL
            )
            located = MissionItem(cmd, frame, item.x, item.y, _f32(cm * 0.01))
        else:
            located = MissionItem(cmd, Frame.GLOBAL)
        p = (item.param1, item.param2, item.param3, item.param4)
        if cmd in (Command.NAV_WAYPOINT, Command.NAV_TAKEOFF):
            kept = (_trunc(p[0]), 0.0, 0.0, 0.0)
        elif cmd == Command.NAV_LAND:
            kept = (_trunc(p[0]), 0.0, 0.0, -1.0 if p[3] < 0 else 1.0)
        elif cmd == Command.NAV_LOITER_UNLIM:
            kept = (0.0, 0.0, _trunc(p[2]), 0.0)
        elif cmd == Command.NAV_RETURN_TO_LAUNCH:
            kept = (0.0, 0.0, 0.0, 0.0)
        elif cmd == mavlink.MAV_CMD_DO_CHANGE_SPEED:
            kept = (_trunc(p[0]), _f32(p[1]), _trunc(p[2]), 0.0)
        else:
            kept = (p[0], p[1], p[2], p[3])
        return replace(located, param1=kept[0], param2=kept[1], param3=kept[2], param4=kept[3])

    def complete(self, items: Sequence[MissionItem], mt: int) -> Completion:
        """A fence is validated and sized as ``AC_PolyFence_loader::write_fence`` does."""
        if mt != MissionType.FENCE:
            return Completion(_ACCEPTED)
        problem = _ardupilot_fence_problem(items)
        if problem is not None:
            return Completion(mavlink.MAV_MISSION_ERROR, (problem, "Fence validation failed"))
        bytes_free = self.storage.fence_bytes
        if bytes_free is not None and fence_storage_bytes(items) > bytes_free:
            return Completion(mavlink.MAV_MISSION_ERROR, ("Fence exceeds storage size",))
        return Completion(_ACCEPTED)

    def read(self, stored: Sequence[MissionItem], seq: int, mt: int) -> MissionItem:
        """Item 0 of the mission reads as the vehicle's home."""
        if mt == MissionType.MISSION and seq == 0:
            lat, lon, amsl = self.home
            return MissionItem(Command.NAV_WAYPOINT, Frame.GLOBAL, deg_e7(lat), deg_e7(lon), amsl)
        return stored[seq]

    def first_seq(self, mission: Sequence[MissionItem]) -> int:
        """Item 1: item 0 is home."""
        return 1 if mission else 0

    most_jumps_in_a_row = 64  # get_next_cmd's max_loops
    takeoff_flies_to_position = False  # Copter's, Plane's, QuadPlane's take-off: from here
    tracked_jumps = 100
    """AP_MISSION_MAX_NUM_DO_JUMP_COMMANDS (SITL, HAL_MEM_CLASS_500 and up): jumps counted; a
    jump beyond them reads as having run the most times (32767), so it is never taken."""

    def jump_repeats(self, item: MissionItem) -> int | None:
        """``jump.num_times``: param2 as an ``int16`` (65535 wraps to -1); -1 repeats forever."""
        n = int(_trunc(item.param2)) & 0xFFFF
        n = n - 0x10000 if n >= 0x8000 else n
        return None if n == -1 else n

    def jump_target(self, item: MissionItem, count: int) -> int | None:
        """``jump.target`` (a ``uint16``); 0 (home) or past the end ends the mission."""
        target = int(_trunc(item.param1)) & 0xFFFF
        return target if 0 < target < count else None

    def _jumps_left(self, runs: dict[int, int], seq: int, repeats: int) -> bool:
        if seq not in runs and len(runs) >= self.tracked_jumps:
            return False
        return super()._jumps_left(runs, seq, repeats)

    def start_refusal(
        self, mission: Sequence[MissionItem], fence: Sequence[MissionItem], *, landed: bool
    ) -> tuple[int, str] | None:
        """``ModeAuto::init``: armed and landed, the first NAV command must be a TAKEOFF."""
        if landed and not starts_with_takeoff(list(mission)):
            return mavlink.MAV_RESULT_FAILED, "Auto: Missing Takeoff Cmd"
        return None


def _ardupilot_fence_problem(items: Sequence[MissionItem]) -> str | None:
    """The first complaint of ``AC_PolyFence_loader::validate_fence`` about ``items``, or None."""
    left = 0  # vertices still expected in the polygon under way
    want = 0
    count = 0
    return_points = 0
    for item in items:
        kind = _AP_FENCE_TYPE.get(item.command, 0)
        if item.command in POLYGON_FENCE_COMMANDS:
            n = int(_trunc(item.param1))
            if n < 3:
                return f"Invalid vertex count ({max(n, 0)})"
            if left == 0:
                left, want, count = n, kind, n
            elif kind != want:
                return f"Received incorrect vertex type (want={want} got={kind})"
            elif n != count:
                return f"Unexpected vertex count want={count} got={n}"
            left -= 1
        elif left:
            return f"Received incorrect type (want={want} got={kind})"
        elif item.command in CIRCLE_FENCE_COMMANDS and not item.param1 > 0:
            return "Non-positive circle radius"
        elif item.command == Command.NAV_FENCE_RETURN_POINT:
            return_points += 1
            if return_points > 1:
                return "Multiple return points"
        if abs(item.x) > 900_000_000 or abs(item.y) > 1_800_000_000:
            return "Bad lat or lon"
    return "Incorrect item count" if left else None


@dataclass(frozen=True)
class PX4Params:
    """The PX4 parameters the mission checks read.

    Attributes
    ----------
    mis_dist_1wp_m
        ``MIS_DIST_1WP``: the first waypoint must be nearer home than this, metres (0: off).
        PX4 1.14's default.
    mis_dist_wps_m
        ``MIS_DIST_WPS``: most distance between consecutive waypoints, metres (0: off, as on
        releases without the parameter).
    nav_acc_rad_m
        ``NAV_ACC_RAD``: acceptance radius; a take-off must climb at least 1 m above it, metres.
    """

    mis_dist_1wp_m: float = 10_000.0
    mis_dist_wps_m: float = 0.0
    nav_acc_rad_m: float = 2.0


class PX4(Personality):
    """PX4's conventions (module docstring)."""

    flavour = Flavour.PX4
    legacy_requests = False
    mission_frames = _ABSOLUTE | _RELATIVE
    upload_timeout_s = 5.0  # MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT
    nacks_wrong_seq = False
    honours_cancel = True
    one_transfer = True  # one _state for every mission type

    def __init__(
        self, home: tuple[float, float, float], storage: Storage, params: PX4Params | None = None
    ) -> None:
        super().__init__(home, storage)
        self.params = params or PX4Params()

    def abandoned(self, mission_type: int) -> Completion:
        """``MavlinkMissionManager::send``: "Operation timeout", no ACK."""
        return Completion(None, ("Operation timeout",))

    def busy(self, message: str) -> Completion:
        """Ignored, with a STATUSTEXT."""
        text = {
            "MISSION_CLEAR_ALL": "WPM: IGN CLEAR CMD: Busy",
            "MISSION_REQUEST_LIST": "Mission download request ignored, already active",
        }.get(message, "WPM: REJ. CMD: Busy")
        return Completion(None, (text,))

    def check(self, item: MissionItem, mt: int) -> int:
        """The shared checks, then a fence polygon needs 3 vertices and a circle a radius."""
        result = super().check(item, mt)
        if result != _ACCEPTED or mt != MissionType.FENCE:
            return result
        if item.command in POLYGON_FENCE_COMMANDS and not item.param1 >= 3:
            return mavlink.MAV_MISSION_INVALID_PARAM1
        if item.command in CIRCLE_FENCE_COMMANDS and not item.param1 > 0:
            return mavlink.MAV_MISSION_INVALID_PARAM1
        return _ACCEPTED

    def complete(self, items: Sequence[MissionItem], mt: int) -> Completion:
        """A fence whose polygons are not runs of ``param1`` vertices is refused (MISSION_ERROR).

        PX4 reads a stored polygon as ``vertex_count`` items from its first vertex
        (``Geofence::_updateFence``); one whose count disagrees with its vertices would be read
        across the next polygon, so the upload is refused and the old fence stays.
        """
        if mt == MissionType.FENCE:
            try:
                fence_zones(items)
            except MissionError as e:
                text = f"Geofence: {e.where}: bad vertex count"  # STATUSTEXT: 50 chars
                return Completion(mavlink.MAV_MISSION_ERROR, (text,))
        return Completion(_ACCEPTED)

    def store(self, item: MissionItem, mt: int) -> MissionItem:
        """As sent, but yaw (param4) as an angle in [0, 360)."""
        yaw = mt == MissionType.MISSION and item.command in _YAW_COMMANDS
        if yaw and math.isfinite(item.param4):
            return replace(item, param4=_f32(item.param4 % 360.0))
        return item

    most_jumps_in_a_row = 10  # MissionBase::MAX_JUMP_ITERATION
    takeoff_flies_to_position = True  # climbs, then goes to it as a waypoint (mission.cpp)

    def jump_repeats(self, item: MissionItem) -> int | None:
        """``do_jump_repeat_count``: param2 as a ``uint16``, as SITL converts it (-1: 65535).

        C++ leaves a negative float's conversion to ``uint16_t`` undefined: x86-64 (SITL) goes
        through a 32-bit ``int`` and keeps the low 16 bits, so -1 is 65535; an ARM board's
        ``vcvt`` saturates, so -1 is 0 there (no jump at all). PX4 has no "forever".
        """
        return int(_trunc(item.param2)) & 0xFFFF

    def jump_target(self, item: MissionItem, count: int) -> int | None:
        """``do_jump_mission_index`` (an ``int16``); outside the mission: PX4_ERROR, it ends."""
        target = int(_trunc(item.param1))
        return target if 0 <= target < count else None

    def _after_jumps(self, mission: Sequence[MissionItem], seq: int) -> int | None:
        """PX4's item after 10 jumps in a row: the one reached, unread.

        ``getNonJumpItem`` stops reading there and makes it current; a DO_JUMP there is then
        an item reached at once.
        """
        return seq if 0 <= seq < len(mission) else None

    def feasibility(
        self, mission: Sequence[MissionItem], fence: Sequence[MissionItem]
    ) -> tuple[str, ...]:
        """The first complaint of each of ``FeasibilityChecker``'s checks, in order."""
        if not mission:
            return ()
        texts = [
            t
            for t in (
                self._item_problem(mission),
                self._takeoff_problem(mission),
                self._distance_problem(mission),
                self._geofence_problem(mission, fence),
            )
            if t
        ]
        return tuple(texts)

    def start_refusal(
        self, mission: Sequence[MissionItem], fence: Sequence[MissionItem], *, landed: bool
    ) -> tuple[int, str] | None:
        """An infeasible mission is refused (DENIED)."""
        if self.feasibility(mission, fence):
            return mavlink.MAV_RESULT_DENIED, "Switching to Mission is currently not available"
        return None

    # -- FeasibilityChecker ----------------------------------------------------------------

    def _item_problem(self, mission: Sequence[MissionItem]) -> str | None:
        if mission[0].command == Command.NAV_LAND:
            return "Mission rejected: starts with landing"
        return None

    def _takeoff_problem(self, mission: Sequence[MissionItem]) -> str | None:
        seen_position = False
        for item in mission:
            if item.command == Command.NAV_TAKEOFF:
                alt = item.z - self.home[2] if item.frame in _ABSOLUTE else item.z
                if alt - 1.0 < self.params.nav_acc_rad_m:
                    return "Mission rejected: Takeoff altitude too low!"
                if seen_position:
                    return "Mission rejected: takeoff not first waypoint item"
            seen_position = seen_position or item.has_position
        return None

    def _distance_problem(self, mission: Sequence[MissionItem]) -> str | None:
        p = self.params
        placed = [it for it in mission if it.has_position or it.command == _CONDITION_GATE]
        if placed and p.mis_dist_1wp_m > 0:
            d = math.hypot(*self._geo(placed[0].x, placed[0].y))
            if d >= p.mis_dist_1wp_m:
                return f"First waypoint too far away: {int(d)}m, {int(p.mis_dist_1wp_m)} max"
        for a, b in itertools.pairwise(placed):
            (ax, ay), (bx, by) = self._geo(a.x, a.y), self._geo(b.x, b.y)
            d = math.hypot(bx - ax, by - ay)
            if p.mis_dist_wps_m > 0 and d > p.mis_dist_wps_m:
                return (
                    f"Distance between waypoints too far: {int(d)} meters, "
                    f"{int(p.mis_dist_wps_m)} max."
                )
            if d < 0.05 and _CONDITION_GATE in (a.command, b.command):
                return f"Distance between waypoint and gate too close: {int(d)} meters"
        return None

    def _geofence_problem(
        self, mission: Sequence[MissionItem], fence: Sequence[MissionItem]
    ) -> str | None:
        if not fence:
            return None
        inside, outside, inside_c, outside_c = fence_zones(fence)
        keep = [Polygon([self.frame.point_to_local(v) for v in r]) for r in inside]
        keep += [Point(self.frame.point_to_local(c.center)).buffer(c.radius_m) for c in inside_c]
        avoid = [Polygon([self.frame.point_to_local(v) for v in r]) for r in outside]
        avoid += [Point(self.frame.point_to_local(c.center)).buffer(c.radius_m) for c in outside_c]
        allowed = shapely.union_all(keep) if keep else None
        banned = shapely.union_all(avoid) if avoid else None
        for i, item in enumerate(mission):
            if not item.has_position:
                continue
            p = Point(self._geo(item.x, item.y))
            if (allowed is not None and not allowed.covers(p)) or (
                banned is not None and banned.contains(p)
            ):
                return f"Geofence violation for waypoint {i + 1}"
        return None


def personality(
    flavour: Flavour,
    home: tuple[float, float, float],
    storage: Storage | None = None,
    *,
    px4: PX4Params | None = None,
) -> Personality:
    """The personality of ``flavour`` for a vehicle at ``home``.

    ``storage`` defaults to the flavour's SITL storage; ``px4`` are PX4's check parameters.
    """
    if flavour is Flavour.ARDUPILOT:
        return ArduPilot(home, storage or ARDUPILOT_SITL)
    return PX4(home, storage or PX4_SITL, px4)
