"""The vehicle side of the mission protocol and of the commands, for the simulated vehicle.

Uploads of missions, geofences and rally points item by item (one session per ground station,
with the refusals, timeouts and in-place storage of the vehicle's personality), downloads,
clears, the current item, and COMMAND_LONG (arm, start, hold, return, set current). A mixin of
:class:`~.vehicle.SimVehicle`, whose loop dispatches each message to its ``_on_<message>``
handler here.
"""

from __future__ import annotations

import logging
import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

from ..mavlink.wire import item_from_msg, item_message, mavlink
from ..mission import MissionItem
from ..vocabulary import Command, MissionType
from .kinematics import KinematicFlight
from .personalities import Completion, Personality

log = logging.getLogger(__name__)

_ACCEPTED = mavlink.MAV_MISSION_ACCEPTED
_REREQUEST_GAP_S = 0.03
"""Wall seconds after a request within which a copy of the previous item is taken for a duplicate."""


def _whole(value: float) -> int | None:
    """``value`` as an int if it is a whole number (a command parameter), else None (NaN, 2.5)."""
    if not math.isfinite(value) or value != int(value):
        return None
    return int(value)


@dataclass
class _Upload:
    mission_type: int
    count: int
    items: list[MissionItem]
    last_activity: float
    last_request: float


class ProtocolHandlers(KinematicFlight):
    """Message handlers of :class:`~.vehicle.SimVehicle`: a mixin; the vehicle has the state."""

    _rules: Personality
    _sessions: dict[tuple[int, int], _Upload]
    _last_done: OrderedDict[tuple[int, int], tuple[int, int]]
    _gcs: tuple[int, int]
    _uploads: int

    def _ack(self, result: int, mission_type: int) -> None:
        self._link.mav.mission_ack_send(*self._gcs, result, mission_type)

    def _answer(self, answer: Completion, mission_type: int, gcs: tuple[int, int]) -> None:
        """Send ``answer``'s STATUSTEXTs, then its MISSION_ACK (if any) to ``gcs``."""
        for text in answer.texts:
            self._say(text)
        if answer.result is not None:
            self._link.mav.mission_ack_send(*gcs, answer.result, mission_type)

    def _receiving(self, mission_type: int) -> bool:
        """Whether an upload under way makes the vehicle busy for ``mission_type``."""
        if self._rules.one_transfer:
            return bool(self._sessions)
        return any(up.mission_type == mission_type for up in self._sessions.values())

    def _busy(self, msg: Any, mission_type: int) -> bool:
        """Answer ``msg`` as busy if an upload makes the vehicle so; whether it did."""
        types = list(self._stored) if mission_type == MissionType.ALL else [mission_type]
        if not any(self._receiving(t) for t in types):
            return False
        self._answer(self._rules.busy(msg.get_type()), mission_type, self._gcs)
        return True

    def _say(self, text: str, severity: int = mavlink.MAV_SEVERITY_WARNING) -> None:
        """Send a STATUSTEXT (at most 50 characters, as the message holds)."""
        self._link.mav.statustext_send(severity, text.encode()[:50])

    def _request(self, seq: int, mission_type: int) -> None:
        legacy = self.config.legacy_requests
        if self._rules.legacy_requests if legacy is None else legacy:
            self._link.mav.mission_request_send(*self._gcs, seq, mission_type)
        else:
            self._link.mav.mission_request_int_send(*self._gcs, seq, mission_type)

    def _on_mission_count(self, msg: Any, now: float) -> None:
        mt, n = int(msg.mission_type), int(msg.count)
        if mt not in self._stored:
            self._ack(mavlink.MAV_MISSION_UNSUPPORTED, mt)
            return
        forced = self.config.force_nack
        if forced is not None and forced[1] == -1:
            self._ack(forced[0], mt)
            return
        if n > self._rules.capacity(mt):
            self._ack(mavlink.MAV_MISSION_NO_SPACE, mt)
            for text in self._rules.no_space(mt, n):
                self._say(text)
            return
        if n == 0:
            self._clear(mt)
            self._ack(_ACCEPTED, mt)
            return
        if self._gcs not in self._sessions and len(self._sessions) >= self.config.max_sessions:
            log.info("refused an upload from %s: %d uploads in progress", self._gcs, n)
            self._ack(mavlink.MAV_MISSION_DENIED, mt)
            return
        self._sessions[self._gcs] = _Upload(mt, n, [], now, now)
        if self._rules.stores_as_received(mt) and len(self._stored[mt]) > n:
            del self._stored[mt][n:]  # AP_Mission::truncate: the old items beyond the new count
            self._in_place_change(mt)
        self._request(0, mt)

    def _on_mission_item(self, msg: Any, now: float) -> None:
        if self.config.accept_float_items:
            self._on_mission_item_int(msg, now)

    def _on_mission_item_int(self, msg: Any, now: float) -> None:
        mt, seq = int(msg.mission_type), int(msg.seq)
        gcs = self._gcs
        up = self._sessions.get(gcs)
        if up is None or up.mission_type != mt:
            # The ACK of a finished upload was lost and the last item comes again: ACK again.
            if self._last_done.get(gcs) == (mt, seq + 1):
                self._ack(_ACCEPTED, mt)
            return
        expected = len(up.items)
        if seq != expected:
            self._wrong_seq(up, seq, now)
            return
        up.last_activity = now
        try:
            item = item_from_msg(msg)
        except (ValueError, OverflowError):  # a float MISSION_ITEM with a NaN or infinite x, y
            item = None
        result = mavlink.MAV_MISSION_INVALID if item is None else self._rules.check(item, mt)
        forced = self.config.force_nack
        if result == _ACCEPTED and forced is not None and forced[1] == seq:
            result = forced[0]
        in_place = self._rules.stores_as_received(mt)
        if result == _ACCEPTED and in_place and seq > len(self._stored[mt]):
            result = mavlink.MAV_MISSION_ERROR  # past the end of the list (another upload cut it)
        if item is None or result != _ACCEPTED:
            # An error ends the transfer; what was stored as it came stays.
            del self._sessions[gcs]
            self._ack(result, mt)
            return
        kept = self._rules.store(item, mt)
        up.items.append(kept)
        if in_place:  # AP_Mission::replace_cmd, or add_cmd at the end
            self._stored[mt][seq : seq + 1] = [kept]
            self._in_place_change(mt)
        if len(up.items) < up.count:
            self._request(len(up.items), mt)
            up.last_request = now
            return
        self._finish(gcs, up)

    def _wrong_seq(self, up: _Upload, seq: int, now: float) -> None:
        """An item that is not the one asked for: dropped, and the upload goes on.

        ArduPilot answers INVALID_SEQUENCE and does not count it as activity; PX4 ignores it but
        it keeps the transfer alive. The ground station resending the item before the one we
        want means our request was lost, so ask again; but not for a copy that comes hard on the
        heels of our request (a duplicate), or each duplicate would breed more. (The real ones
        ask again on a retry timer, ArduPilot's of 1 s; asking at once keeps tests quick.)
        """
        if self._rules.nacks_wrong_seq:
            self._ack(mavlink.MAV_MISSION_INVALID_SEQUENCE, up.mission_type)
        else:
            up.last_activity = now
        expected = len(up.items)
        if seq == expected - 1 and now - up.last_request >= _REREQUEST_GAP_S:
            self._request(expected, up.mission_type)
            up.last_request = now

    def _in_place_change(self, mt: int) -> None:
        """Items of ``mt`` were overwritten during an upload (ArduPilot): what the vehicle flies.

        On the ground it will start from the first item. In flight, ArduCopter's mission change
        detector restarts the command at the current index (``ModeAuto::run``,
        ``AP_Mission::restart_current_nav_cmd``), so the vehicle heads for the item now stored
        there; if the list was cut below that index the restart fails, and the command under
        way (held in memory) is flown out, after which the mission ends.
        """
        if mt != MissionType.MISSION:
            return
        if not self._flying:
            self._current = self._rules.first_seq(self._mission)
        elif self._current < len(self._mission):
            self._plan_legs()
        else:
            self._legs = self._legs[:1]

    def _finish(self, gcs: tuple[int, int], up: _Upload) -> None:
        """The last item of ``up`` came: validate, store and ACK, then run the mission checks."""
        mt = up.mission_type
        del self._sessions[gcs]
        done = self._rules.complete(up.items, mt)
        if done.result != _ACCEPTED:
            self._answer(done, mt, gcs)  # the old items stay
            return
        for text in done.texts:
            self._say(text)
        whole = not self._rules.stores_as_received(mt)
        if whole:
            self._stored[mt] = up.items  # switched to whole, as PX4's other storage slot
        self._last_done[gcs] = (mt, up.count)
        self._last_done.move_to_end(gcs)
        while len(self._last_done) > self.config.max_sessions:
            self._last_done.popitem(last=False)
        self._uploads += 1
        if whole and mt == MissionType.MISSION:
            self._mission_replaced()  # else followed item by item (_in_place_change)
        self._ack(_ACCEPTED, mt)
        self._send_current()
        if mt != MissionType.RALLY:
            fence = self._stored[MissionType.FENCE]
            for text in self._rules.feasibility(self._mission, fence):
                self._say(text, mavlink.MAV_SEVERITY_CRITICAL)

    def _on_mission_ack(self, msg: Any, now: float) -> None:
        cancelled = int(msg.type) == mavlink.MAV_MISSION_OPERATION_CANCELLED
        if cancelled and self._rules.honours_cancel and self._sessions.pop(self._gcs, None):
            log.info("upload from %s cancelled by the ground station", self._gcs)

    def _on_mission_request_list(self, msg: Any, now: float) -> None:
        mt = int(msg.mission_type)
        if mt not in self._stored:
            self._ack(mavlink.MAV_MISSION_UNSUPPORTED, mt)
            return
        if not self._busy(msg, mt):
            self._link.mav.mission_count_send(*self._gcs, len(self._stored[mt]), mt)

    def _on_mission_request_int(self, msg: Any, now: float) -> None:
        self._serve(msg, float_item=False)

    def _on_mission_request(self, msg: Any, now: float) -> None:
        if self.config.answer_float_requests:
            self._serve(msg, float_item=True)

    def _serve(self, msg: Any, *, float_item: bool) -> None:
        mt, seq = int(msg.mission_type), int(msg.seq)
        stored = self._stored.get(mt)
        if stored is None:
            self._ack(mavlink.MAV_MISSION_UNSUPPORTED, mt)
            return
        if self._busy(msg, mt):
            return
        if not 0 <= seq < len(stored):
            self._ack(mavlink.MAV_MISSION_INVALID_SEQUENCE, mt)
            return
        current = int(mt == MissionType.MISSION and seq == self._current)
        item = self._rules.read(stored, seq, mt)
        self._link.send(item_message(item, seq, self._gcs, current=current, as_float=float_item))

    def _on_mission_clear_all(self, msg: Any, now: float) -> None:
        mt = int(msg.mission_type)
        if (mt in self._stored or mt == MissionType.ALL) and self._busy(msg, mt):
            return
        if mt == MissionType.ALL:
            for t in self._stored:
                self._clear(t)
        elif mt in self._stored:
            self._clear(mt)
        else:
            self._ack(mavlink.MAV_MISSION_UNSUPPORTED, mt)
            return
        self._ack(_ACCEPTED, mt)

    def _clear(self, mt: int) -> None:
        self._stored[mt] = []
        self._last_done.clear()
        if mt == MissionType.MISSION:
            self._flying = False
            self._current = 0
            self._send_current()

    def _on_mission_set_current(self, msg: Any, now: float) -> None:
        self._set_current(int(msg.seq))
        self._send_current()

    def _set_current(self, seq: int) -> bool:
        if not 0 <= seq < len(self._mission):
            return False
        self._current = seq
        if self._flying:
            self._plan_legs()
        return True

    def _mission_replaced(self) -> None:
        """A new mission is stored: where the vehicle goes on from.

        On the ground it starts from the first item; in flight it flies on to the item at the
        current index of the new mission (as ArduCopter's mission change detector restarts the
        current command), until told another.
        """
        if self._flying:
            self._current = min(self._current, len(self._mission) - 1)
            self._plan_legs()
        else:
            self._current = self._rules.first_seq(self._mission)

    def _on_command_long(self, msg: Any, now: float) -> None:
        cmd = int(msg.command)
        result = mavlink.MAV_RESULT_ACCEPTED
        if cmd == Command.COMPONENT_ARM_DISARM:
            arm = _whole(msg.param1)
            if arm not in (0, 1):
                result = mavlink.MAV_RESULT_DENIED  # NaN, 0.5, 7: neither arm nor disarm
            elif arm == 1:
                self.armed = True
            elif self._flying and self._pos[2] > 0.1:
                result = mavlink.MAV_RESULT_DENIED
            else:
                self.armed = self._flying = False
        elif cmd == Command.MISSION_START:
            if not self.armed or not self._mission:
                result = mavlink.MAV_RESULT_DENIED
            elif not self._flying and (refusal := self._refusal()) is not None:
                result = refusal
            elif not self._flying:
                self._current = max(self._current, self._rules.first_seq(self._mission))
                self._plan_legs()
                self._flying = True
                self._next_position = 0.0  # stream at the flight rate from now on
        elif cmd in (Command.NAV_LOITER_UNLIM, Command.NAV_RETURN_TO_LAUNCH):
            if not self._flying:
                result = mavlink.MAV_RESULT_DENIED
            else:
                self._hold(home=cmd == Command.NAV_RETURN_TO_LAUNCH)
        elif cmd == Command.DO_SET_MISSION_CURRENT:
            seq = _whole(msg.param1)
            if seq is None or not self._set_current(seq):
                result = mavlink.MAV_RESULT_DENIED
        else:
            result = mavlink.MAV_RESULT_UNSUPPORTED
        self._link.mav.command_ack_send(cmd, result)

    def _refusal(self) -> int | None:
        """The MAV_RESULT refusing MISSION_START now (told in a STATUSTEXT), or None."""
        fence = self._stored[MissionType.FENCE]
        refused = self._rules.start_refusal(self._mission, fence, landed=self._pos[2] <= 0.1)
        if refused is None:
            return None
        self._say(refused[1], mavlink.MAV_SEVERITY_CRITICAL)
        return refused[0]
