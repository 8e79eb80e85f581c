"""What each autopilot stores: item limits and ArduPilot's fence storage, as their sources size them.

Read from ArduPilot's ``libraries/AC_Fence/AC_PolyFence_loader.cpp`` and
``libraries/GCS_MAVLink/MissionItemProtocol*.cpp`` (Copter 4.5/4.6, SITL) and PX4's
``src/modules/mavlink/mavlink_mission.cpp`` with ``src/lib/dataman/dataman.h`` (``MAX_COUNT``:
``DM_KEY_WAYPOINTS_OFFBOARD_0_MAX``, ``DM_KEY_FENCE_POINTS_MAX``, ``DM_KEY_SAFE_POINTS_MAX``). A
real board may hold more or less (ArduPilot's fence can live on the SD card, ``FENCE`` storage
differs by board), so a ground station treats these as the likely limits, and the vehicle's own
answer (MAV_MISSION_NO_SPACE, or a STATUSTEXT) as the truth.

Both the simulated vehicle's personalities (:mod:`uav_planner.sim.personalities`) and the upload's
fit check and failure report (:mod:`uav_planner.mavlink.upload`) take their numbers and rules from
here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .mission import Flavour, MissionItem
from .vocabulary import (
    CIRCLE_FENCE_COMMANDS,
    POLYGON_FENCE_COMMANDS,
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


def storage(flavour: Flavour) -> Storage:
    """The storage a vehicle of ``flavour`` likely has (its SITL's)."""
    return ARDUPILOT_SITL if flavour is Flavour.ARDUPILOT else PX4_SITL


def stored_as_received(flavour: Flavour, mission_type: int) -> bool:
    """Whether an upload of ``mission_type`` overwrites the vehicle's items as each one arrives.

    ArduPilot's missions and rally points do: ``MissionItemProtocol::handle_mission_count``
    cuts the stored list to the new count (``AP_Mission::truncate``, ``AP_Rally::truncate``),
    and ``handle_mission_item`` writes each accepted item straight to storage
    (``AP_Mission::replace_cmd`` / ``add_cmd``), so an upload that ends early leaves the first
    items new and the rest from before. Its fence is gathered in memory and written when the
    last item has come (``MissionItemProtocol_Fence::complete``). PX4 writes every mission type
    to the storage slot not in use (``_transfer_dataman_id`` in ``mavlink_mission.cpp``) and
    switches to it only once the last item is in, so a failed upload changes nothing.
    """
    return flavour is Flavour.ARDUPILOT and mission_type in (MissionType.MISSION, MissionType.RALLY)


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
