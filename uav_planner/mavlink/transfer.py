"""The mission protocol's two transfers as state machines: an upload and a download under way.

Each answers the vehicle's messages one at a time (a request, an item, an ACK), keeps the step
timer that only progress resets and the counts of answers without progress, and cancels the
transfer on every error the ground station raises (:class:`~.client.Vehicle` runs them). They
talk through the vehicle's :class:`~.transport.Link` and read its clock, so that they run the same
on a socket and on an in-memory link.
"""

from __future__ import annotations

import logging
import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from ..errors import MavlinkError, MavlinkResult
from ..mission import MissionItem
from ..vocabulary import mission_type_name, position_scale

if TYPE_CHECKING:
    from .client import Vehicle
from .wire import (
    Progress,
    command_name,
    item_from_msg,
    item_message,
    mavlink,
    mission_result,
    result_name,
)

log = logging.getLogger(__name__)


class Transfer(ABC):
    """What an upload and a download share: the vehicle, the mission type, the step timer."""

    vehicle: Vehicle
    mt: int
    call: str
    end: float
    step_end: float
    tries_left: int

    @abstractmethod
    def _waiting_for(self) -> str:
        """What the step waits for, for the error messages."""

    @abstractmethod
    def _chatter(self) -> str:
        """The answers that made no progress, for the error messages."""

    @abstractmethod
    def _resend(self) -> None:
        """Send the step's message again."""

    def _on_silence(self) -> None:
        """No progress in the step: send again, or fail if no retries are left."""
        if self.vehicle._clock() >= self.end:
            return  # the loop raises the overall deadline
        if self.tries_left == 0:
            raise self._fail(self.vehicle._timeout(self.call, self._waiting_for(), self._chatter()))
        self.tries_left -= 1
        self._restart_step()
        self._resend()

    def _restart_step(self) -> None:
        self.step_end = self.vehicle._clock() + self.vehicle.step_timeout_s

    def _fail(self, error: MavlinkError) -> MavlinkError:
        """``error``, after cancelling the transfer (:meth:`Vehicle._cancel`)."""
        self.vehicle._cancel(self.mt)
        return error

    def _misbehaved(self, what: str) -> MavlinkError:
        return self._fail(MavlinkError(MavlinkResult.PROTOCOL, self.call, f"the vehicle {what}"))


class Upload(Transfer):
    """One mission upload under way: its state, and a handler for each thing the vehicle does.

    The step timer (``step_end``, ``tries_left``) and the counts of answers without progress
    (``repeats``, ``past_end``, ``stale_acks``) start again whenever the vehicle asks for a new
    item; ``totals`` counts those answers over the whole upload, for the error messages. Every
    error the ground station raises cancels the transfer first; a refusal from the vehicle does
    not, since the vehicle has ended it.
    """

    _TYPES = ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK")

    def __init__(
        self,
        vehicle: Vehicle,
        items: Sequence[MissionItem],
        mt: int,
        call: str,
        progress: Progress | None,
        end: float,
    ) -> None:
        self.vehicle = vehicle
        self.items = items
        self.n = len(items)
        self.mt = mt
        self.call = call
        self.progress = progress
        self.end = end
        self.started = self.vehicle._clock()
        self.limit = vehicle.repeat_limit
        self.highest = -1  # the highest item number sent so far
        self.tries_left = vehicle.retries
        self.step_end = 0.0
        # Answers since the last progress that did not move the transfer on, and all of them.
        self.repeats: dict[int, int] = {}
        self.past_end = 0
        self.stale_acks = 0
        self.totals = {
            "repeated requests": 0,
            "requests past the end": 0,
            "early ACKs": 0,
            "INVALID_SEQUENCE ACKs": 0,
        }

    @property
    def stored(self) -> int | None:
        """Items the vehicle is known to have taken: it asked for each next one (None: none)."""
        return None if self.highest < 0 else self.highest

    def run(self) -> None:
        """Send the count, then answer the vehicle until it accepts the last item."""
        self._send_count()
        self._restart_step()
        while True:
            now = self.vehicle._clock()
            if now >= self.end:
                overdue = self.vehicle._overdue(
                    self.call, self.started, self._waiting_for() + self._chatter()
                )
                raise self._fail(overdue)
            msg = self.vehicle._wait(self._TYPES, self._ours, min(self.step_end, self.end) - now)
            if msg is None:
                self._on_silence()
            elif msg.get_type() == "MISSION_ACK":
                if self._on_ack(msg):
                    return
            else:
                self._on_request(int(msg.seq))

    # -- what the vehicle did --------------------------------------------------------------

    def _resend(self) -> None:
        """Send the last message again: the vehicle then repeats its last request or ACK."""
        if self.highest < 0:
            self._send_count()
        else:
            item = self.items[self.highest]
            self.vehicle._link.send(item_message(item, self.highest, self.vehicle.target))

    def _on_ack(self, msg: Any) -> bool:
        """Handle a MISSION_ACK; True when it accepts the whole upload."""
        wrong_seq = msg.type == mavlink.MAV_MISSION_INVALID_SEQUENCE
        unasked = self.vehicle.flavour.conventions.refuses_unasked_item
        if wrong_seq and unasked and self.highest >= 0:
            # ArduPilot answers an item it did not ask for (a duplicate, or a resend that crossed
            # its request) this way and goes on asking (MissionItemProtocol::handle_mission_item).
            self._no_progress("INVALID_SEQUENCE ACKs", "MISSION_ACKs of INVALID_SEQUENCE")
            return False
        if msg.type != mavlink.MAV_MISSION_ACCEPTED:
            if msg.type == mavlink.MAV_MISSION_NO_SPACE:
                # ArduPilot tells its limit just after this ACK ("Only 70 items are supported").
                linger = min(0.25, self.vehicle.step_timeout_s)
                self.vehicle._wait(("STATUSTEXT",), lambda m: True, linger)
            raise MavlinkError(mission_result(msg.type), self.call, self._refusal(msg.type))
        if self.highest == self.n - 1:
            log.info("%s: %d items accepted", self.call, self.n)
            return True
        # A stale or duplicated ACK of an earlier transfer; a stream of them is a flood.
        self._no_progress("early ACKs", "accepting MISSION_ACKs")
        return False

    def _no_progress(self, total: str, what: str) -> None:
        """Count an ACK that does not end the upload (``what``, under ``totals[total]``).

        Too many since the last progress are a flood.
        """
        self.stale_acks += 1
        self.totals[total] += 1
        if self.stale_acks > self.limit:
            raise self._misbehaved(
                f"sent {self.stale_acks} {what} before asking for item "
                f"{self.highest + 1} of {self.n} (an ACK flood)"
            )

    def _on_request(self, seq: int) -> None:
        """Handle a MISSION_REQUEST[_INT] for item ``seq``: send it, if it exists."""
        if not 0 <= seq < self.n:
            self._on_past_end(seq)
            return
        self.vehicle._link.send(item_message(self.items[seq], seq, self.vehicle.target))
        if seq > self.highest:
            self._advance(seq)
        else:
            self._on_repeat(seq)

    def _on_past_end(self, seq: int) -> None:
        """Count a request for an item past the end; too many since the last progress fail."""
        # Ignored, not NACKed: an ACK from the ground station would end the vehicle's side of the
        # transfer.
        self.past_end += 1
        self.totals["requests past the end"] += 1
        if self.past_end > self.limit:
            raise self._misbehaved(
                f"asked {self.past_end} times for items past the end (item {seq} of {self.n}, "
                f"numbered 0 to {self.n - 1})"
            )

    def _advance(self, seq: int) -> None:
        """Progress: item ``seq`` is the highest asked for yet, so the step starts afresh."""
        self.highest = seq
        self.tries_left = self.vehicle.retries
        self._restart_step()
        self.repeats.clear()
        self.past_end = self.stale_acks = 0
        if self.progress is not None:
            self.progress(seq + 1, self.n)

    def _on_repeat(self, seq: int) -> None:
        """Count a request for an item already sent; too many since the last progress fail."""
        self.repeats[seq] = self.repeats.get(seq, 0) + 1
        self.totals["repeated requests"] += 1
        asked = sum(self.repeats.values())
        if asked <= self.limit:
            return
        if len(self.repeats) == 1:
            raise self._misbehaved(
                f"asked for item {seq} {asked} times without {self._next_step()}"
            )
        raise self._misbehaved(
            f"went back over items {min(self.repeats)} to {max(self.repeats)} with {asked} "
            f"requests without {self._next_step()} (its requests cycle)"
        )

    # -- helpers ---------------------------------------------------------------------------

    def _ours(self, msg: Any) -> bool:
        return bool(msg.mission_type == self.mt)

    def _send_count(self) -> None:
        count = mavlink.MAVLink_mission_count_message(*self.vehicle.target, self.n, self.mt)
        self.vehicle._link.send(count)

    def _waiting_for(self) -> str:
        if self.highest == self.n - 1:
            return "MISSION_ACK"
        return f"request for item {self.highest + 1}"

    def _next_step(self) -> str:
        if self.highest == self.n - 1:
            return "sending its MISSION_ACK"
        return f"asking for item {self.highest + 1}"

    def _chatter(self) -> str:
        seen = ", ".join(f"{k} {what}" for what, k in self.totals.items() if k)
        return f" (meanwhile the vehicle sent {seen})" if seen else ""

    def _refusal(self, result: int) -> str:
        """The detail of a refusing MISSION_ACK: the count, or the last item sent."""
        name = result_name(result)
        said = self.vehicle._said(self.started)
        if self.highest < 0:
            return f"the vehicle refused the count of {self.n} items ({name}){said}"
        command = command_name(self.items[self.highest].command)
        return f"item {self.highest} ({command}) refused with {name}{said}"


def _checked_item(msg: Any, seq: int) -> MissionItem | str:
    """The item of a MISSION_ITEM[_INT], or what makes it no mission item.

    Parameters may be NaN (unset) but not infinite; z must be finite; a float MISSION_ITEM's
    x/y must be finite and fit the int32 of MISSION_ITEM_INT once scaled.
    """
    name = f"item {seq} ({command_name(int(msg.command))})"
    for field_name in ("param1", "param2", "param3", "param4"):
        if math.isinf(getattr(msg, field_name)):
            return f"{name} with {field_name} = {getattr(msg, field_name)}, not a number"
    if not math.isfinite(msg.z):
        return f"{name} with z = {msg.z}, not a finite number"
    if msg.get_type() == "MISSION_ITEM":
        scale = position_scale(msg.frame)
        for field_name in ("x", "y"):
            v = getattr(msg, field_name)
            if not (math.isfinite(v) and abs(v * scale) < 2**31 - 1):
                return (
                    f"{name} as MISSION_ITEM with {field_name} = {v:g}, outside int32 once scaled"
                )
    return item_from_msg(msg)


class Download(Transfer):
    """One download under way: MISSION_REQUEST_LIST → MISSION_COUNT → each item → MISSION_ACK.

    The step timer (``step_end``, ``tries_left``) and the counts of answers without progress
    (``odd``) start again when the count or the next item comes; ``totals`` counts those answers
    over the whole download, for the error messages. Every error the ground station raises ends
    the vehicle's side first (MISSION_ACK, MAV_MISSION_OPERATION_CANCELLED); a refusal from the
    vehicle does not, since the vehicle has ended it. With ``expected`` (a verifying upload), a
    count other than ``expected`` ends the download at once with ``VERIFY_MISMATCH``.
    """

    _TYPES = (
        "MISSION_COUNT",
        "MISSION_ITEM_INT",
        "MISSION_ITEM",
        "MISSION_ACK",
        "MISSION_REQUEST_INT",
        "MISSION_REQUEST",
    )

    def __init__(
        self,
        vehicle: Vehicle,
        mt: int,
        progress: Progress | None,
        timeout_s: float | None,
        expected: int | None = None,
    ) -> None:
        self.vehicle = vehicle
        self.mt = mt
        self.call = f"download({mission_type_name(mt)})"
        self.progress = progress
        self.timeout_s = timeout_s
        self.expected = expected
        self.started = self.vehicle._clock()
        # Until the count is known, the deadline is that of an empty transfer.
        self.end = vehicle._end(timeout_s, 0, self.started)
        self.limit = vehicle.repeat_limit
        self.n: int | None = None
        self.items: list[MissionItem] = []
        self.tries_left = vehicle.retries
        self.step_end = 0.0
        # Answers since the last progress that did not move the download on, by what they were
        # (with the last one as an example), and all of them.
        self.odd: dict[str, int] = {}
        self.example: dict[str, str] = {}
        self.totals: dict[str, int] = {}
        self.as_float: set[int] = set()  # items that came as the float MISSION_ITEM

    def run(self) -> list[MissionItem]:
        """Ask for the count, then for each item in turn; ACK them all."""
        self._ask()
        self._restart_step()
        while self.n is None or len(self.items) < self.n:
            now = self.vehicle._clock()
            if now >= self.end:
                overdue = self.vehicle._overdue(
                    self.call, self.started, self._waiting_for() + self._chatter()
                )
                raise self._fail(overdue)
            msg = self.vehicle._wait(
                self._TYPES, lambda m: True, min(self.step_end, self.end) - now
            )
            if msg is None:
                self._on_silence()
            else:
                self._on_message(msg)
        self.vehicle._link.send(
            mavlink.MAVLink_mission_ack_message(
                *self.vehicle.target, mavlink.MAV_MISSION_ACCEPTED, self.mt
            )
        )
        log.info("%s: %d items", self.call, self.n)
        return self.items

    # -- what the vehicle did --------------------------------------------------------------

    def _resend(self) -> None:
        """Ask again for what the step waits for."""
        self._ask()

    def _on_message(self, msg: Any) -> None:
        kind = msg.get_type()
        mt = int(msg.mission_type)
        if mt != self.mt:
            self._odd("messages of another mission type", f"{kind} for {mission_type_name(mt)}")
        elif kind == "MISSION_ACK":
            if msg.type == mavlink.MAV_MISSION_OPERATION_CANCELLED and self.n is None:
                # ArduPilot ends an upload it gave up on so (MissionItemProtocol::update); it
                # may cross our request. A refusal of the download names another result.
                self._odd("MISSION_ACKs of OPERATION_CANCELLED", "the end of an upload")
                return
            if msg.type != mavlink.MAV_MISSION_ACCEPTED:
                raise MavlinkError(
                    mission_result(msg.type),
                    self.call,
                    f"refused while waiting for {self._waiting_for()} ({result_name(msg.type)})",
                )
            self._odd("accepting MISSION_ACKs", "nothing was uploaded")
        elif kind == "MISSION_COUNT":
            self._on_count(int(msg.count))
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            self._on_item(msg, int(msg.seq))
        else:
            self._odd("requests for items", f"{kind} for item {msg.seq}; nothing is uploaded")

    def _on_count(self, count: int) -> None:
        if self.n is None:
            if self.expected is not None and count != self.expected:
                raise self._fail(
                    MavlinkError(
                        MavlinkResult.VERIFY_MISMATCH,
                        self.call,
                        f"uploaded {self.expected} items but the vehicle holds {count}",
                    )
                )
            self.n = count
            self.end = self.vehicle._end(self.timeout_s, count, self.started)
            self._advance()
        elif count == self.n:
            self._odd("repeated MISSION_COUNTs", f"{count} items")
        else:
            raise self._misbehaved(
                f"changed its count from {self.n} to {count} during the download "
                f"(at item {len(self.items)})"
            )

    def _on_item(self, msg: Any, seq: int) -> None:
        kind = msg.get_type()
        got = len(self.items)
        if self.n is None:
            self._odd("items before its MISSION_COUNT", f"{kind} {seq}")
        elif seq == got:
            item = _checked_item(msg, seq)
            if isinstance(item, str):
                raise self._misbehaved(f"sent {item}")
            self.items.append(item)
            if kind == "MISSION_ITEM":
                self.as_float.add(seq)
            if self.progress is not None:
                self.progress(got + 1, self.n)
            self._advance()
        elif seq >= self.n:
            self._odd("items past the end", f"item {seq} of {self.n}, numbered 0 to {self.n - 1}")
        elif seq < got:
            self._odd("items already received", f"item {seq} again")
        else:
            self._odd("items out of order", f"item {seq} when item {got} was asked for")

    def _odd(self, what: str, example: str) -> None:
        """Count an answer without progress; too many of one kind since the last progress fail."""
        self.odd[what] = self.odd.get(what, 0) + 1
        self.totals[what] = self.totals.get(what, 0) + 1
        self.example[what] = example
        if self.odd[what] > self.limit:
            raise self._misbehaved(
                f"sent {self.odd[what]} {what} ({example}) without sending {self._waiting_for()}"
            )

    def _advance(self) -> None:
        """Progress: the count or the next item came, so the step starts afresh."""
        self.tries_left = self.vehicle.retries
        self.odd.clear()
        self._restart_step()
        if self.n is not None and len(self.items) < self.n:
            self._ask()

    # -- helpers ---------------------------------------------------------------------------

    def _ask(self) -> None:
        """Send the request of the current step: the list, or the next item."""
        link, target = self.vehicle._link, self.vehicle.target
        if self.n is None:
            link.send(mavlink.MAVLink_mission_request_list_message(*target, self.mt))
        else:
            link.send(
                mavlink.MAVLink_mission_request_int_message(*target, len(self.items), self.mt)
            )

    def _waiting_for(self) -> str:
        if self.n is None:
            return "MISSION_COUNT"
        return f"item {len(self.items)} of {self.n}"

    def _chatter(self) -> str:
        seen = ", ".join(f"{k} {what}" for what, k in self.totals.items())
        return f" (meanwhile the vehicle sent {seen})" if seen else ""
