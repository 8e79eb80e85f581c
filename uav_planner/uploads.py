"""What ``uav-planner upload FILE`` sends: a file's mission, fence and rally sets, checked."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .mission import Flavour
from .vocabulary import MissionType

UPLOAD_PARTS = ("mission", "fence", "rally")
"""What ``upload --only`` can name, in the order they are sent."""


def sets_from_file(
    path: str | Path,
    only: Sequence[str] | None = None,
    *,
    fence: bool = False,
    fence_near_route_m: float | None = None,
) -> Callable[[Flavour], tuple[list[tuple[int, list[Any]]], list[str]]]:
    """Read and check ``path`` now; the result builds its sets for a vehicle's flavour.

    The file is read by content, as ``plan`` reads it: a mission (``.plan`` or WPL 110) with
    its fence and rally points, or a fence or rally file alone (WPL 110 or MAVProxy's lists).
    Items follow the vehicle's flavour (its heartbeat), whatever the file's layout. Every leg
    that leaves is checked against the geofence that goes with it, from home, before sending.

    Parameters
    ----------
    path
        The file to send.
    only
        The parts to send, in :data:`UPLOAD_PARTS` order (``upload --only``); default: the
        mission, and with ``fence`` all three.
    fence
        Send the geofence and rally points too (``upload --fence``).
    fence_near_route_m
        Send only the zones within this many metres of the route, fitted to the vehicle's fence
        storage (``--fence-near-route``, metres); needs the mission among the parts.

    Returns
    -------
    Callable
        For a vehicle's flavour: the ``(mission type, items)`` sets to send, and notes.

    Raises
    ------
    MissionFileError
        The file cannot be read, or holds one list that ``only`` does not name.
    OptionsError
        ``fence_near_route_m`` without the mission.
    RouteError
        A leg of the mission leaves the free space.
    """
    from .errors import MissionFileError, OptionsError
    from .geometry.safety import check_mission
    from .io import read_item_file, read_mission
    from .items import fence_items, rally_items, wire_items
    from .mavlink.upload import fence_sets
    from .vocabulary import mission_type_name

    path = Path(path)
    parts = only or (UPLOAD_PARTS if fence else ("mission",))
    alone = read_item_file(path)
    if alone is not None:
        mt, items = alone
        if only is not None and tuple(only) != (mission_type_name(mt),):
            raise MissionFileError(
                path,
                "",
                f"holds {mission_type_name(mt)} items only, so --only {','.join(only)} "
                "cannot be sent from it",
                f"give --only {mission_type_name(mt)}, or a .plan",
            )
        return lambda flavour: ([(mt, items)], [])
    near = fence_near_route_m if "fence" in parts else None
    if near is not None and "mission" not in parts:
        raise OptionsError(
            "--fence-near-route fits the fence to the mission's route: add mission to --only"
        )
    mission = read_mission(path, start_goal=False)
    geofence = fence_items(mission)
    if "mission" in parts:  # a mission not sent is not checked (its fence still makes a space)
        check_mission(mission)

    def plan_sets(flavour: Flavour) -> tuple[list[tuple[int, list[Any]]], list[str]]:
        items = wire_items(mission, flavour)
        notes: list[str] = []
        extra: list[tuple[int, list[Any]]] = [
            (MissionType.FENCE, geofence),
            (MissionType.RALLY, rally_items(mission)),
        ]
        if near is not None:
            extra, notes = fence_sets(mission, items, flavour, fence_near_route_m=near)
        every: dict[str, tuple[int, list[Any]]] = {"mission": (MissionType.MISSION, items)}
        every.update(zip(("fence", "rally"), extra, strict=True))
        return [every[name] for name in parts], notes

    return plan_sets
