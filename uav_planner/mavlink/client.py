"""The ground-station side of the MAVLink mission protocol, on pymavlink.

``connect(url)`` waits for a vehicle's heartbeat and returns a :class:`Vehicle` that uploads,
downloads and clears missions, geofences and rally points with the retries the protocol asks for
(mavlink.io/en/services/mission.html): MISSION_COUNT → MISSION_REQUEST_INT (the deprecated
MISSION_REQUEST is answered too) → MISSION_ITEM_INT → MISSION_ACK. A step that gets no answer is
tried again; only when the retries are spent is it an error. The ground station sends its own
heartbeat about once a second throughout, since a vehicle listening on ``udpin`` learns where to
answer from it.

Every transfer is bounded twice. Each step (the count, each item, the final ACK) has a timer that
only progress resets: an answer that does not move the transfer on (a repeated request, a stale
ACK, a request past the end) is answered or ignored, counted, and never buys more time. And the
whole transfer has an overall deadline, :func:`transfer_deadline_s`, which a caller's
``timeout_s`` can only shorten. A vehicle that keeps talking without progress fails with a
``PROTOCOL`` error naming what it did. When an upload fails on the ground station's side (a
timeout, the deadline, a misbehaving vehicle), it cancels the transfer (MISSION_ACK with
MAV_MISSION_OPERATION_CANCELLED), so that the vehicle keeps its old items.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ActionError, ActionResult, MavlinkError, MavlinkResult
from ..mission import Flavour, MissionItem
from ..vocabulary import Command, MissionType, mission_type_name
from .readback import verify_readback
from .transfer import Download, Upload
from .transport import Link
from .wire import (
    Progress,
    command_name,
    gcs_heartbeat,
    is_signed,
    mavlink,
    mission_result,
    result_name,
    through_float,
)

log = logging.getLogger(__name__)


def _action_result(value: int, command: int) -> tuple[ActionResult, str]:
    """The :class:`ActionResult` of a COMMAND_ACK result and the detail naming the command.

    Unknown values give ``MAV_RESULT_FAILED``, with the number in the detail.
    """
    name = command_name(command)
    if value in ActionResult._value2member_map_:
        return ActionResult(value), f"{name} refused"
    return ActionResult.MAV_RESULT_FAILED, f"{name} answered MAV_RESULT {value}"


def transfer_deadline_s(n_items: int, step_timeout_s: float, retries: int) -> float:
    """The overall deadline of one transfer of ``n_items`` items, seconds.

    ``(2 × (n_items + 2) + retries + 1) × step_timeout_s``. The count, each item and the final ACK
    are ``n_items + 2`` steps; each may take two step timeouts (a lost message and its retry), and
    one of them may use every retry besides. A clear is a transfer of 0 items; a download counts
    from its request with the number of items the vehicle announced; a verified upload gets the
    download's deadline on top of its own.

    Parameters
    ----------
    n_items
        Items in the transfer.
    step_timeout_s
        How long each step waits for its answer before trying again, seconds.
    retries
        How many times a step is tried again.

    Returns
    -------
    float
        Seconds.
    """
    return (2 * (n_items + 2) + retries + 1) * step_timeout_s


def _frame_system(bad: Any) -> int | None:
    """The sender's system id in the header of a BAD_DATA frame, if it has a whole header."""
    data = bytes(getattr(bad, "data", b""))
    if len(data) >= 6 and data[0] == mavlink.PROTOCOL_MARKER_V2:
        return data[5]
    if len(data) >= 4 and data[0] == mavlink.PROTOCOL_MARKER_V1:
        return data[3]
    return None


@dataclass(frozen=True)
class FlightLog:
    """What a vehicle streamed while flying its mission.

    Attributes
    ----------
    positions
        ``(N, 3)`` latitude, longitude (degrees) and altitude above home (metres) from
        GLOBAL_POSITION_INT, in the order received.
    reached
        Mission item numbers from MISSION_ITEM_REACHED, in the order received.
    """

    positions: NDArray[np.float64]
    reached: tuple[int, ...]


class Vehicle:
    """A connected vehicle. Use :func:`connect` to make one; close it (or use ``with``) when done.

    Attributes
    ----------
    target
        ``(system, component)`` ids learned from the vehicle's heartbeat.
    flavour
        ArduPilot or PX4 conventions, from HEARTBEAT.autopilot.
    autopilot
        The MAV_AUTOPILOT value of the heartbeat.
    repeat_limit
        How many answers one upload step takes without progress (requests for items already
        sent, requests past the end, accepting ACKs before the last item) before the vehicle is
        called misbehaving: ``3 × (retries + 1)``, room for a duplicating, reordering link.
    """

    def __init__(
        self,
        link: Link,
        url: str,
        heartbeat: Any,
        *,
        step_timeout_s: float,
        retries: int,
        signed: bool,
        signed_heartbeats: int = 0,
        unsigned_heartbeats: int = 0,
    ) -> None:
        self._link = link
        self._clock = link.clock
        self.url = url
        self.target: tuple[int, int] = (heartbeat.get_srcSystem(), heartbeat.get_srcComponent())
        self.autopilot = int(heartbeat.autopilot)
        self.flavour = Flavour.of_autopilot(self.autopilot)
        self.step_timeout_s = step_timeout_s
        self.retries = retries
        self._signed = signed
        self.repeat_limit = 3 * (retries + 1)
        # From the vehicle's own system: refused signatures, and accepted messages by signature.
        self._bad_signatures = 0
        self._signed_seen = signed_heartbeats
        self._unsigned_seen = unsigned_heartbeats
        self._next_heartbeat = 0.0
        self._texts: deque[tuple[float, str]] = deque(maxlen=32)
        """The vehicle's recent STATUSTEXTs with their arrival (the link's clock, seconds)."""

    def texts_since(self, since: float) -> list[str]:
        """The STATUSTEXTs the vehicle sent since ``since`` (the link's clock), oldest first.

        Only those that came while a call of this class was listening are kept (the last 32).
        """
        return [text for t, text in self._texts if t >= since]

    def _said(self, since: float) -> str:
        """`` (the vehicle said: …)`` with its STATUSTEXTs since ``since``, or ``""``."""
        texts = self.texts_since(since)
        return f" (the vehicle said: {'; '.join(texts)})" if texts else ""

    @property
    def link(self) -> Link:
        """The link (:class:`~.transport.Link`), for messages this class does not wrap."""
        return self._link

    # -- context manager -------------------------------------------------------------------

    def __enter__(self) -> Vehicle:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Close the link."""
        self._link.close()

    # -- waiting ---------------------------------------------------------------------------

    def _heartbeat(self) -> None:
        now = self._clock()
        if now >= self._next_heartbeat:
            self._link.send(gcs_heartbeat())
            self._next_heartbeat = now + 1.0

    def _wait(
        self, types: Sequence[str], accept: Callable[[Any], bool], timeout_s: float
    ) -> Any | None:
        """The first message of ``types`` from the vehicle that ``accept`` takes, or None.

        None once ``timeout_s`` (seconds) has passed; keeps the heartbeat going meanwhile. The
        wait ends at a fixed time, whatever else arrives. Messages from the vehicle are counted
        as signed or unsigned, and refused signatures only when the frame names the vehicle's
        system, so that junk on the link says nothing about signing.
        """
        deadline = self._clock() + timeout_s
        wanted = [*types, "BAD_DATA", "HEARTBEAT", "STATUSTEXT"]
        own = self._link.source[0]
        while True:
            self._heartbeat()
            left = deadline - self._clock()
            if left <= 0:
                return None
            msg = self._link.recv(wanted, min(left, 0.05))
            if msg is None:
                continue
            if msg.get_type() == "BAD_DATA":
                signature = "signature" in str(getattr(msg, "reason", ""))
                if signature and _frame_system(msg) == self.target[0]:
                    self._bad_signatures += 1
                continue
            if (msg.get_srcSystem(), msg.get_srcComponent()) != self.target:
                continue
            if is_signed(msg):
                self._signed_seen += 1
            else:
                self._unsigned_seen += 1
            if msg.get_type() == "STATUSTEXT":
                self._texts.append((self._clock(), str(msg.text).rstrip("\x00")))
            if msg.get_type() not in types:
                continue
            if getattr(msg, "target_system", own) not in (0, own):
                continue
            if accept(msg):
                return msg

    def _timeout(self, call: str, waiting_for: str, chatter: str = "") -> MavlinkError:
        tries = self.retries + 1
        detail = f"no {waiting_for} after {tries} tries of {self.step_timeout_s:g} s{chatter}"
        if self._signed and self._bad_signatures:
            return MavlinkError(
                MavlinkResult.SIGNING,
                call,
                f"{detail}; {self._bad_signatures} replies with a bad or missing signature were "
                "refused (wrong signing key?)",
            )
        if not self._signed and self._signed_seen and not self._unsigned_seen:
            detail += (
                "; the vehicle signs its messages, so it likely refuses ours (give its signing key)"
            )
        return MavlinkError(MavlinkResult.TIMEOUT, call, detail)

    def _end(self, timeout_s: float | None, n_items: int, started: float | None = None) -> float:
        """The time (the link's clock) by which a transfer of ``n_items`` items must end.

        That is ``started`` (default: now) plus its :func:`transfer_deadline_s`, or plus
        ``timeout_s`` if sooner.
        """
        budget = transfer_deadline_s(n_items, self.step_timeout_s, self.retries)
        if timeout_s is not None:
            budget = min(budget, max(0.0, timeout_s))
        return (self._clock() if started is None else started) + budget

    def _overdue(self, call: str, started: float, waiting_for: str) -> MavlinkError:
        spent = self._clock() - started
        return MavlinkError(
            MavlinkResult.TIMEOUT,
            call,
            f"overall deadline passed after {spent:.3g} s, waiting for {waiting_for}",
        )

    def _cancel(self, mt: int) -> None:
        """Tell the vehicle the transfer is over (the protocol's cancel).

        PX4 then ends it at once; ArduPilot ignores it and ends an upload by its own timeout.
        """
        cancel = mavlink.MAV_MISSION_OPERATION_CANCELLED
        self._link.send(mavlink.MAVLink_mission_ack_message(*self.target, cancel, mt))

    # -- mission protocol ------------------------------------------------------------------

    def upload(
        self,
        items: Sequence[MissionItem],
        mission_type: int | None = None,
        *,
        verify: bool = True,
        progress: Progress | None = None,
        timeout_s: float | None = None,
    ) -> None:
        """Upload ``items`` as the vehicle's mission, geofence or rally points.

        Parameters
        ----------
        items
            The items, numbered by their position. An empty list clears that mission type with
            MISSION_CLEAR_ALL (never a zero-count upload).
        mission_type
            A :class:`~uav_planner.vocabulary.MissionType`; default: the items' own
            ``mission_type`` (mission if empty).
        verify
            Download the items again and compare them one by one as the vehicle's autopilot
            stores them (:func:`~uav_planner.mavlink.readback.readback_differences`: command,
            position to 1e-7°, altitude in the same reference, the parameters it keeps).
        progress
            Called with ``(items sent, items in all)`` as the vehicle asks for new items.
        timeout_s
            Overall bound on the call, upload and read-back together, seconds. Each transfer
            also ends by its own :func:`transfer_deadline_s`, whichever comes first.

        Raises
        ------
        MavlinkError
            The vehicle refused the upload (``result`` names the MAV_MISSION_RESULT and the detail
            the item), a step went unanswered through every retry or the overall deadline passed
            (``TIMEOUT``, or ``SIGNING`` when the replies were refused for their signature), the
            vehicle kept answering without progress (``PROTOCOL``: the same item asked for over
            and over, requests cycling through the items, requests past the end, a flood of
            ACKs), or the read-back differs (``VERIFY_MISMATCH``). A failed transfer's error
            says in ``stored`` how many items the vehicle took before it; ArduPilot keeps them
            over its previous mission or rally points (it stores items as they arrive), PX4
            keeps its previous ones whole (:func:`~uav_planner.mavlink.upload.upload_sets`
            words what the vehicle then holds).
        """
        if mission_type is not None:
            mt = mission_type
        else:
            mt = items[0].mission_type if items else MissionType.MISSION
        call = f"upload({mission_type_name(mt)})"
        for seq, item in enumerate(items):
            if item.mission_type != mt:
                raise MavlinkError(
                    MavlinkResult.PROTOCOL,
                    call,
                    f"item {seq} has mission_type {item.mission_type}, not {mt}",
                )
        started = self._clock()
        if not items:
            self.clear(mt, timeout_s=timeout_s)
        else:
            self._upload(items, mt, call, progress, self._end(timeout_s, len(items)))
        if verify:
            left = None if timeout_s is None else timeout_s - (self._clock() - started)
            reading = Download(self, mt, None, left, expected=len(items))
            try:
                got = reading.run()
            except MavlinkError as e:
                raise MavlinkError(e.result, call, f"reading the items back: {e.detail}") from None
            # Items that came back as float MISSION_ITEMs carry float32 positions.
            sent = [
                through_float(it) if i in reading.as_float else it for i, it in enumerate(items)
            ]
            verify_readback(sent, got, call, self.flavour)
            log.info("%s: %d items verified", call, len(items))

    def _upload(
        self,
        items: Sequence[MissionItem],
        mt: int,
        call: str,
        progress: Progress | None,
        end: float,
    ) -> None:
        """Send ``items`` (MISSION_COUNT, then each item as asked) and wait for the accepting ACK.

        ``end`` is the time (the link's clock) by which the transfer must end; :class:`~.transfer.Upload` does the
        work.
        """
        n = len(items)
        if n > 0xFFFF:
            raise MavlinkError(MavlinkResult.PROTOCOL, call, f"{n} items is more than 65535")
        transfer = Upload(self, items, mt, call, progress, end)
        try:
            transfer.run()
        except MavlinkError as e:
            raise MavlinkError(e.result, e.call, e.detail, stored=transfer.stored) from None

    def download(
        self,
        mission_type: int = MissionType.MISSION,
        *,
        progress: Progress | None = None,
        timeout_s: float | None = None,
    ) -> list[MissionItem]:
        """Read the vehicle's mission, geofence or rally points.

        Items may come as MISSION_ITEM_INT or as the deprecated float MISSION_ITEM. As in an
        upload, each step's timer only progress resets: answers that do not move the download on
        (items with other numbers, items of another mission type, repeated counts, stale ACKs,
        requests) are counted and ignored, and too many since the last progress are an error.

        Parameters
        ----------
        mission_type
            A :class:`~uav_planner.vocabulary.MissionType` (mission, fence or rally).
        progress
            Called with ``(items received, items in all)``.
        timeout_s
            Overall bound on the call, seconds; it also ends by :func:`transfer_deadline_s` of
            the count the vehicle announced, whichever comes first.

        Returns
        -------
        list of MissionItem
            The items in order.

        Raises
        ------
        MavlinkError
            A step went unanswered through every retry or the overall deadline passed
            (``TIMEOUT``/``SIGNING``), the vehicle refused (``result`` names why), or it
            misbehaved (``PROTOCOL``: too many answers without progress, a count that changes
            during the download, an item that cannot be a mission item, such as an infinite
            parameter).
        """
        return Download(self, mission_type, progress, timeout_s).run()

    def clear(
        self, mission_type: int = MissionType.MISSION, *, timeout_s: float | None = None
    ) -> None:
        """Clear the vehicle's mission, geofence, rally points or all of them.

        ``mission_type`` (:class:`~uav_planner.vocabulary.MissionType`) picks which; the clear is
        one MISSION_CLEAR_ALL, answered by a MISSION_ACK of that type addressed to this ground
        station, and then the list is read back: it must be empty (ArduPilot: home only).

        Parameters
        ----------
        mission_type
            What to clear.
        timeout_s
            Overall bound on the call, seconds (and at most :func:`transfer_deadline_s` of 0
            items).

        Raises
        ------
        MavlinkError
            No ACK through every retry or by the deadline, a refusal naming its result, or a
            vehicle that still holds items after accepting (``PROTOCOL``).
        """
        mt = mission_type
        call = f"clear({mission_type_name(mt)})"
        started = self._clock()
        end = self._end(timeout_s, 0)
        own = self._link.source

        def answers(m: Any) -> bool:  # the ACK of this request: its type, addressed to us
            return bool(m.mission_type == mt and (m.target_system, m.target_component) == own)

        for _ in range(self.retries + 1):
            left = end - self._clock()
            if left <= 0:
                raise self._overdue(call, started, "MISSION_ACK")
            self._link.send(mavlink.MAVLink_mission_clear_all_message(*self.target, mt))
            msg = self._wait(("MISSION_ACK",), answers, min(self.step_timeout_s, left))
            if msg is None:
                continue
            if msg.type != mavlink.MAV_MISSION_ACCEPTED:
                raise MavlinkError(
                    mission_result(msg.type), call, f"refused with {result_name(msg.type)}"
                )
            self._check_cleared(mt, call, end)
            return
        if self._clock() >= end:
            raise self._overdue(call, started, "MISSION_ACK")
        raise self._timeout(call, "MISSION_ACK")

    def _check_cleared(self, mission_type: int, call: str, end: float) -> None:
        """Read the cleared lists back: an accepting ACK alone does not show that they are empty.

        ArduPilot keeps its home as mission item 0; a vehicle that refuses to list its rally
        points (PX4 has none) holds none.

        Raises
        ------
        MavlinkError
            The vehicle still holds items (``PROTOCOL``), or reading them back failed.
        """
        kinds = (
            (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)
            if mission_type == MissionType.ALL
            else (mission_type,)
        )
        for mt in kinds:
            home = self.flavour.conventions.first_seq if mt == MissionType.MISSION else 0
            try:
                held = len(self.download(mt, timeout_s=max(end - self._clock(), 1e-3)))
            except MavlinkError as e:
                if mt == MissionType.RALLY and e.result < MavlinkResult.TIMEOUT:
                    continue
                raise MavlinkError(
                    e.result, call, f"reading the {mission_type_name(mt)} back: {e.detail}"
                ) from None
            if held > home:
                raise MavlinkError(
                    MavlinkResult.PROTOCOL,
                    call,
                    f"the vehicle acknowledged the clear but still holds {held} items"
                    + (f" of its {mission_type_name(mt)}" if len(kinds) > 1 else ""),
                )

    # -- commands and flight ---------------------------------------------------------------

    def command(self, command: int, *params: float) -> None:
        """Send COMMAND_LONG ``command`` (up to 7 parameters) and wait for an accepting COMMAND_ACK.

        Parameters
        ----------
        command
            A MAV_CMD id (:class:`~uav_planner.vocabulary.Command` or any other).
        params
            param1 … param7 (missing ones are 0).

        Raises
        ------
        ActionError
            The vehicle refused; ``result`` is its MAV_RESULT.
        MavlinkError
            ``TIMEOUT`` (or ``SIGNING``) without an ACK through every retry.
        """
        self._command(f"command({command_name(command)})", command, *params)

    def _command(self, call: str, command: int, *params: float) -> None:
        p = [*params, *([0.0] * (7 - len(params)))]
        sent = self._clock()
        for confirmation in range(self.retries + 1):
            self._link.send(
                mavlink.MAVLink_command_long_message(*self.target, command, confirmation, *p)
            )
            msg = self._wait(("COMMAND_ACK",), lambda m: m.command == command, self.step_timeout_s)
            if msg is None:
                continue
            if msg.result != ActionResult.MAV_RESULT_ACCEPTED:
                result, detail = _action_result(int(msg.result), command)
                raise ActionError(result, call, detail + self._said(sent))
            return
        raise self._timeout(call, "COMMAND_ACK")

    def arm(self) -> None:
        """Arm the vehicle (MAV_CMD_COMPONENT_ARM_DISARM). Raises as :meth:`command`."""
        self._command("arm()", Command.COMPONENT_ARM_DISARM, 1.0)

    def start_mission(self) -> None:
        """Start the mission from its current item (MAV_CMD_MISSION_START). Raises as :meth:`command`."""
        self._command("start_mission()", Command.MISSION_START, 0.0, 0.0)

    def set_current(self, seq: int) -> None:
        """Make ``seq`` the current mission item (MAV_CMD_DO_SET_MISSION_CURRENT).

        Raises as :meth:`command`.
        """
        self._command(f"set_current({seq})", Command.DO_SET_MISSION_CURRENT, float(seq))

    def follow(self, last_seq: int, timeout_s: float, *, times: int = 1) -> FlightLog:
        """Record the streamed positions until MISSION_ITEM_REACHED for ``last_seq``.

        Parameters
        ----------
        last_seq
            The mission item whose arrival ends the recording.
        timeout_s
            Longest wait, seconds.
        times
            Arrivals at ``last_seq`` that end it (more than 1: passes of a mission's loop).

        Raises
        ------
        MavlinkError
            ``TIMEOUT`` if ``last_seq`` is not reached within ``timeout_s``.
        """
        positions: list[tuple[float, float, float]] = []
        reached: list[int] = []
        deadline = self._clock() + timeout_s
        while True:
            msg = self._wait(
                ("GLOBAL_POSITION_INT", "MISSION_ITEM_REACHED"),
                lambda m: True,
                max(0.0, deadline - self._clock()),
            )
            if msg is None:
                raise MavlinkError(
                    MavlinkResult.TIMEOUT,
                    "follow()",
                    f"item {last_seq} not reached in {timeout_s:g} s (reached {reached})",
                )
            if msg.get_type() == "GLOBAL_POSITION_INT":
                positions.append((msg.lat / 1e7, msg.lon / 1e7, msg.relative_alt / 1e3))
            elif not reached or reached[-1] != msg.seq:
                reached.append(int(msg.seq))
                if msg.seq == last_seq and reached.count(last_seq) >= times:
                    return FlightLog(
                        np.array(positions, dtype=np.float64).reshape(-1, 3), tuple(reached)
                    )
