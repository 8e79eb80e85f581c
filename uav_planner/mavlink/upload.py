"""Upload a planned route with its geofence and rally points, in the vehicle's own conventions."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from ..errors import MavlinkError, MavlinkResult
from ..geometry.fence_fit import fit_fence
from ..geometry.safety import check_items, check_mission, route_track
from ..items import (
    DEFAULT_STYLE,
    RouteStyle,
    fence_items,
    rally_items,
    starts_with_takeoff,
    wire_items,
)
from ..mission import Flavour, Mission, MissionItem
from ..vocabulary import MissionType, mission_type_name
from .client import Vehicle

if TYPE_CHECKING:
    from ..planning.result import PlanResult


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
    notes
        One line each: what was fitted (``--fence-near-route``), what may not fit or fly on
        this flavour, and the STATUSTEXTs the vehicle sent during the uploads (PX4 tells its
        mission check's verdict this way).
    """

    system: int
    flavour: str
    counts: dict[str, int]
    verified: bool
    notes: tuple[str, ...] = ()

    def to_dict(self, connection: str, *, seconds: float) -> dict[str, Any]:
        """What ``upload --json`` prints, and ``plan --upload --json`` under ``"upload"``.

        ``connection`` is the link's URL; ``seconds`` how long the uploads took (to 1 ms).
        """
        return {
            "connection": connection,
            "system": self.system,
            "flavour": self.flavour,
            "uploads": [
                {"type": t, "items": n, "verified": self.verified} for t, n in self.counts.items()
            ],
            "notes": list(self.notes),
            "seconds": round(seconds, 3),
        }


log = logging.getLogger(__name__)


def flavour_notes(sets: Sequence[tuple[int, Sequence[MissionItem]]], flavour: Flavour) -> list[str]:
    """Warnings, one line each, about what will not fit or fly on a vehicle of ``flavour``.

    Limits are those of the flavour's SITL (:attr:`~uav_planner.autopilots.Conventions.storage`);
    a real board may hold more, so these warn rather than refuse, and the vehicle's answer
    decides.
    """
    autopilot = flavour.conventions
    room = autopilot.storage
    notes = []
    for mt, items in sets:
        name = mission_type_name(mt)
        why = room.fence_room(items) if mt == MissionType.FENCE else None
        if why is None and len(items) > room.items(mt):
            why = f"{len(items)} {name} items, more than the {room.items(mt)} it stores"
        if why is not None:
            hint = "; send less with --fence-near-route M" if mt == MissionType.FENCE else ""
            notes.append(f"the {name} may not fit {autopilot.vehicle}: {why}{hint}")
        if (
            mt == MissionType.MISSION
            and autopilot.needs_takeoff
            and items
            and not starts_with_takeoff(list(items))
        ):
            notes.append(
                "the mission has no TAKEOFF before its first NAV item: ArduCopter refuses "
                'AUTO from the ground ("Auto: Missing Takeoff Cmd")'
            )
    return notes


def fence_sets(
    mission: Mission,
    items: Sequence[MissionItem],
    flavour: Flavour,
    *,
    fence_near_route_m: float | None = None,
) -> tuple[list[tuple[int, list[MissionItem]]], list[str]]:
    """The fence and rally sets to send with ``items``, and notes on what was fitted.

    With ``fence_near_route_m``, only the no-fly zones within that many metres of the route are
    sent, merged and simplified outward (the distance tightened if need be) until the fence fits
    the flavour's storage (:func:`~uav_planner.geometry.fence_fit.fit_fence`), and the route is
    checked again to stay clear of the fence actually sent.

    Raises
    ------
    PlanningError
        The route enters the fence to be sent, or the fence cannot be made to fit.
    """
    notes = []
    sent = mission
    if fence_near_route_m is not None:
        room = flavour.conventions.storage
        fit = fit_fence(
            mission,
            route_track(items),
            near_m=fence_near_route_m,
            room=lambda m: room.fence_room(fence_items(m)),
        )
        sent = fit.mission
        notes.append(fit.describe(fence_near_route_m))
        check_items(items, fence_items(sent))
    return [(MissionType.FENCE, fence_items(sent)), (MissionType.RALLY, rally_items(sent))], notes


def upload_plan(
    vehicle: Vehicle,
    result: PlanResult,
    *,
    fence: bool = True,
    verify: bool = True,
    style: RouteStyle = DEFAULT_STYLE,
    fence_near_route_m: float | None = None,
    progress: Callable[[int, int], None] | None = None,
    timeout_s: float | None = None,
    notify: Callable[[str], None] | None = None,
) -> UploadReport:
    """Upload ``result``'s route, then its geofence and rally points, each read back to verify.

    The route is shaped by ``style`` (as for
    :meth:`~uav_planner.planning.result.PlanResult.mission_items`) in the vehicle's own
    conventions: its heartbeat's flavour, whatever ``style.flavour`` says.

    The route's legs are checked again against the mission's free space before anything is sent.
    ``fence_near_route_m`` sends only the zones near the route, fitted to the vehicle
    (:func:`fence_sets`). ``timeout_s`` bounds all the transfers together, seconds (as in
    :func:`upload_sets`). ``notify`` gets each note as it arises (see :func:`upload_checked`).

    Raises
    ------
    PlanningError
        No route, or the route fails the safety check (nothing is sent).
    MavlinkError
        A transfer failed or did not verify; as :func:`upload_sets`, it says which parts the
        vehicle holds.
    """
    items = result.mission_items(style=replace(style, flavour=vehicle.flavour))
    geofence = fence_items(result.mission)
    # As the items will fly: rounded to 1e-7°, against the zones grown by the clearance, in a
    # frame and free space of the check's own (independent of the planner's workspace).
    check_items(items, geofence, clearance_m=result.mission.clearance_m)
    sets: list[tuple[int, list[MissionItem]]] = [(MissionType.MISSION, items)]
    notes: list[str] = []
    if fence:
        extra, notes = fence_sets(
            result.mission, items, vehicle.flavour, fence_near_route_m=fence_near_route_m
        )
        sets += extra
    return upload_checked(
        vehicle, sets, notes, verify=verify, progress=progress, timeout_s=timeout_s, notify=notify
    )


def upload_mission(
    vehicle: Vehicle,
    mission: Mission,
    *,
    fence: bool = True,
    verify: bool = True,
    fence_near_route_m: float | None = None,
    progress: Callable[[int, int], None] | None = None,
    timeout_s: float | None = None,
    notify: Callable[[str], None] | None = None,
) -> UploadReport:
    """Upload a whole mission's items (a routed one's), then its geofence and rally points.

    The items go in the vehicle's layout (:func:`~uav_planner.items.wire_items`: home first for
    ArduPilot, DO_JUMP targets as its sequence numbers). Every leg they fly, the return home
    included, is checked again against the fence and zones first. The other parameters are as
    for :func:`upload_plan`.

    Raises
    ------
    MissionError
        An item cannot be uploaded as it is (an unset altitude).
    PlanningError
        A leg fails the safety check (nothing is sent).
    MavlinkError
        As :func:`upload_sets`.
    """
    items = wire_items(mission, vehicle.flavour)
    check_mission(mission, autopilot=vehicle.flavour.autopilot)
    sets: list[tuple[int, list[MissionItem]]] = [(MissionType.MISSION, items)]
    notes: list[str] = []
    if fence:
        extra, notes = fence_sets(
            mission, items, vehicle.flavour, fence_near_route_m=fence_near_route_m
        )
        sets += extra
    return upload_checked(
        vehicle, sets, notes, verify=verify, progress=progress, timeout_s=timeout_s, notify=notify
    )


def upload_checked(
    vehicle: Vehicle,
    sets: Sequence[tuple[int, Sequence[MissionItem]]],
    notes: Sequence[str] = (),
    *,
    verify: bool = True,
    progress: Callable[[int, int], None] | None = None,
    timeout_s: float | None = None,
    notify: Callable[[str], None] | None = None,
) -> UploadReport:
    """:func:`upload_sets` with the flavour's warnings first and the vehicle's STATUSTEXTs after.

    ``sets`` are in the vehicle's layout and already checked against the fence. ``notes`` and
    those of :func:`flavour_notes` go to ``notify`` (else the log) before anything is sent, the
    vehicle's STATUSTEXTs once the uploads are done; the report holds them all.

    Raises
    ------
    MavlinkError
        As :func:`upload_sets`.
    """
    tell = notify or (lambda note: log.info("%s", note))
    notes = [*notes, *flavour_notes(sets, vehicle.flavour)]
    for note in notes:
        tell(note)
    started = time.monotonic()
    counts = upload_sets(vehicle, sets, verify=verify, progress=progress, timeout_s=timeout_s)
    said = [f"the vehicle said: {t}" for t in vehicle.texts_since(started)]
    for note in said:
        tell(note)
    return UploadReport(vehicle.target[0], vehicle.flavour.value, counts, verify, (*notes, *said))


def upload_sets(
    vehicle: Vehicle,
    sets: Sequence[tuple[int, Sequence[MissionItem]]],
    *,
    verify: bool = True,
    progress: Callable[[int, int], None] | None = None,
    timeout_s: float | None = None,
) -> dict[str, int]:
    """Upload a mission, fence and rally points in turn; on a failure, say what the vehicle holds.

    Uploads are not atomic across mission types and nothing is restored: a fence that fails
    after its mission went through leaves the vehicle with the new mission and its previous
    fence. Restoring would mean reading the old fence first and uploading it again over the
    link that just failed, so the error says instead which parts were sent (and verified) and
    which were not. Within one upload the autopilots differ (:func:`held_after_failure`): PX4
    takes a new mission, fence or rally set only once whole, so a failed one leaves the
    previous one unchanged; ArduPilot overwrites its mission and rally points item by item as
    they arrive (:meth:`~uav_planner.autopilots.Conventions.stored_as_received`), so a failed one leaves
    them incomplete, and the error says not to fly before uploading again or clearing.

    Parameters
    ----------
    vehicle
        The connected vehicle.
    sets
        ``(mission type, items)`` in upload order.
    verify, progress
        As for :meth:`Vehicle.upload`.
    timeout_s
        Overall bound on all the uploads together, seconds (None: each by its own deadline).

    Returns
    -------
    dict of str to int
        Items sent per mission type name.

    Raises
    ------
    MavlinkError
        The first failed upload, its detail extended with what the vehicle now holds, e.g.
        "...; the vehicle holds the new mission (12 items, verified); the fence was refused:
        the vehicle's previous fence is unchanged; rally not sent: it keeps its previous ones",
        or "...; the vehicle's mission is now incomplete (ArduPilot stores items as they
        arrive): items 0-4 are from this upload and any after them are left from its previous
        mission; do not fly it: upload again, or clear it with MISSION_CLEAR_ALL (uav-planner clear)".
    """
    started = time.monotonic()
    counts: dict[str, int] = {}
    for i, (mission_type, batch) in enumerate(sets):
        left = None if timeout_s is None else timeout_s - (time.monotonic() - started)
        try:
            vehicle.upload(batch, mission_type, verify=verify, progress=progress, timeout_s=left)
        except MavlinkError as e:
            held = _held(sets, i, verify, e, vehicle.flavour)
            raise MavlinkError(e.result, e.call, f"{e.detail}; {held}", stored=e.stored) from None
        counts[mission_type_name(mission_type)] = len(batch)
    return counts


def _held(
    sets: Sequence[tuple[int, Sequence[MissionItem]]],
    failed: int,
    verify: bool,
    e: MavlinkError,
    flavour: Flavour,
) -> str:
    """What the vehicle holds after upload number ``failed`` of ``sets`` failed with ``e``."""
    check = "verified" if verify else "not verified"
    done = [f"{mission_type_name(t)} ({len(b)} items, {check})" for t, b in sets[:failed]]
    rest = [mission_type_name(t) for t, _ in sets[failed + 1 :]]
    mt, batch = sets[failed]
    parts = [f"the vehicle holds the new {' and '.join(done)}"] if done else []
    parts.append(held_after_failure(mt, len(batch), e, flavour))
    if rest:
        parts.append(f"{' and '.join(rest)} not sent: it keeps its previous ones")
    return "; ".join(parts)


def held_after_failure(mt: int, n: int, e: MavlinkError, flavour: Flavour) -> str:
    """What a vehicle of ``flavour`` holds of ``mt`` after an upload of ``n`` items failed.

    Read from the autopilots' sources (:meth:`~uav_planner.autopilots.Conventions.stored_as_received`):
    ArduPilot checks the count (NO_SPACE, busy) before it cuts its list to it, then stores each
    item it asks past; it ignores a cancel, so after a ground-station timeout it refuses a clear
    until its own 8 s upload timeout. PX4 and ArduPilot's fence keep the previous set whole.
    ``e.stored`` is how many items the vehicle asked past; unless it refused (``result`` below
    ``TIMEOUT``: it ended the upload), it may have taken the item after them too.
    """
    name = mission_type_name(mt)
    if e.result is MavlinkResult.VERIFY_MISMATCH or e.detail.startswith("reading the items back"):
        return f"the {name} was accepted but did not verify"
    refused = e.result < MavlinkResult.TIMEOUT
    k = e.stored
    if not flavour.conventions.stored_as_received(mt):
        if refused:
            return f"the {name} was refused: the vehicle's previous {name} is unchanged"
        if k == n - 1:  # the last item went; its answer did not come
            return (
                f"the {name} upload ended waiting for the vehicle's answer to its last item: "
                f"the vehicle holds its previous {name} or the new one whole (download to see)"
            )
        return f"the {name} upload was cancelled: the vehicle's previous {name} is unchanged"
    if k is None and refused:
        return f"its previous {name} is unchanged"
    advice = "do not fly it: upload again, or clear it with MISSION_CLEAR_ALL (uav-planner clear)"
    if not refused:
        advice += " once the vehicle gives up the upload (8 s)"
    if k is None:
        return (
            f"the vehicle may have cut its {name} to at most {n} items (ArduPilot does so as the "
            f"count arrives): {advice}"
        )
    status = "may be incomplete" if k == n - 1 and not refused else "is now incomplete"
    if k == 0:
        what = f"its previous {name} was cut to at most {n} items"
        if not refused:
            what += " and item 0 may be from this upload"
    else:
        first = "item 0 is" if k == 1 else f"items 0-{k - 1} are"
        what = (
            f"{'' if refused else 'at least '}{first} from this upload and any after them are "
            f"left from its previous {name}"
        )
    return (
        f"the vehicle's {name} {status} (ArduPilot stores items as they arrive): {what}; {advice}"
    )
