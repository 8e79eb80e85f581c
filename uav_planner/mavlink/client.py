"""The ground-station side of the MAVLink mission protocol, on pymavlink.

``connect(url)`` waits for a vehicle's heartbeat and returns a :class:`Vehicle` that uploads,
downloads and clears missions, geofences and rally points with the retries the protocol asks for
(mavlink.io/en/services/mission.html): MISSION_COUNT → MISSION_REQUEST_INT (the deprecated
MISSION_REQUEST is answered too) → MISSION_ITEM_INT → MISSION_ACK. A step that gets no answer is
tried again; only when the retries are spent is it an error. The ground station sends its own
heartbeat about once a second throughout, since a vehicle listening on ``udpin`` learns where to
answer from it.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ActionError, ActionResult, MavlinkError, MavlinkResult
from ..mission import Flavour, MissionItem
from ..vocabulary import Autopilot, Command, MissionType, mission_type_name
from .wire import (
    GCS_COMPONENT_ID,
    GCS_SYSTEM_ID,
    Progress,
    compare_items,
    enable_signing,
    is_signed,
    item_from_msg,
    mavlink,
    mission_result,
    open_link,
    result_name,
    send_item,
    signing_key,
)

log = logging.getLogger(__name__)


def _command_name(command: int) -> str:
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry is not None else f"command {command}"


def _action_result(value: int, command: int) -> tuple[ActionResult, str]:
    """The :class:`ActionResult` of a COMMAND_ACK result and the detail naming the command.

    Unknown values give ``MAV_RESULT_FAILED``, with the number in the detail.
    """
    name = _command_name(command)
    if value in ActionResult._value2member_map_:
        return ActionResult(value), f"{name} refused"
    return ActionResult.MAV_RESULT_FAILED, f"{name} answered MAV_RESULT {value}"


def _key(key: str | bytes | None) -> bytes | None:
    if key is None or isinstance(key, bytes):
        if key is not None and len(key) != 32:
            raise MavlinkError(
                MavlinkResult.SIGNING, "signing", f"a key must be 32 bytes, got {len(key)}"
            )
        return key
    return signing_key(key)


@dataclass(frozen=True)
class Flight:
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
    """

    def __init__(
        self,
        link: Any,
        url: str,
        heartbeat: Any,
        *,
        step_timeout_s: float,
        retries: int,
        signed: bool,
        vehicle_signs: bool,
    ) -> None:
        self._link = link
        self.url = url
        self.target: tuple[int, int] = (heartbeat.get_srcSystem(), heartbeat.get_srcComponent())
        self.autopilot = int(heartbeat.autopilot)
        self.flavour = Flavour.of_autopilot(self.autopilot)
        self.step_timeout_s = step_timeout_s
        self.retries = retries
        self._signed = signed
        self._vehicle_signs = vehicle_signs
        self._bad_signatures = 0
        self._next_heartbeat = 0.0

    @property
    def link(self) -> Any:
        """The pymavlink connection, for messages this class does not wrap."""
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
        now = time.monotonic()
        if now >= self._next_heartbeat:
            self._link.mav.heartbeat_send(
                mavlink.MAV_TYPE_GCS, Autopilot.INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE
            )
            self._next_heartbeat = now + 1.0

    def _wait(
        self, types: Sequence[str], accept: Callable[[Any], bool], timeout_s: float
    ) -> Any | None:
        """The first message of ``types`` from the vehicle that ``accept`` takes, or None.

        None once ``timeout_s`` (seconds) has passed; keeps the heartbeat going meanwhile.
        """
        deadline = time.monotonic() + timeout_s
        wanted = [*types, "BAD_DATA"]
        own = self._link.mav.srcSystem
        while True:
            self._heartbeat()
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            msg = self._link.recv_match(type=wanted, blocking=True, timeout=min(left, 0.05))
            if msg is None:
                continue
            if msg.get_type() == "BAD_DATA":
                if "signature" in str(getattr(msg, "reason", "")):
                    self._bad_signatures += 1
                continue
            if msg.get_srcSystem() != self.target[0]:
                continue
            if getattr(msg, "target_system", own) not in (0, own):
                continue
            if accept(msg):
                return msg

    def _timeout(self, call: str, waiting_for: str) -> MavlinkError:
        tries = self.retries + 1
        detail = f"no {waiting_for} after {tries} tries of {self.step_timeout_s:g} s"
        if self._signed and self._bad_signatures:
            return MavlinkError(
                MavlinkResult.SIGNING,
                call,
                f"{detail}; {self._bad_signatures} replies with a bad or missing signature were "
                "refused (wrong signing key?)",
            )
        if self._vehicle_signs and not self._signed:
            detail += (
                "; the vehicle signs its messages, so it likely refuses ours (give its signing key)"
            )
        return MavlinkError(MavlinkResult.TIMEOUT, call, detail)

    # -- mission protocol ------------------------------------------------------------------

    def upload(
        self,
        items: Sequence[MissionItem],
        mission_type: int | None = None,
        *,
        verify: bool = True,
        progress: Progress | None = None,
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
            Download the items again and compare them one by one (integers exactly, floats to
            float32 precision, NaN equal to NaN).
        progress
            Called with ``(items sent, items in all)`` as the vehicle asks for new items.

        Raises
        ------
        MavlinkError
            The vehicle refused the upload (``result`` names the MAV_MISSION_RESULT and the detail
            the item), a step went unanswered through every retry (``TIMEOUT``, or ``SIGNING`` when
            the replies were refused for their signature), or the read-back differs
            (``VERIFY_MISMATCH``). The vehicle keeps its previous mission after a refusal.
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
        if not items:
            self.clear(mt)
        else:
            self._upload(items, mt, call, progress)
        if verify:
            try:
                got = self.download(mt)
            except MavlinkError as e:
                raise MavlinkError(e.result, call, f"reading the items back: {e.detail}") from None
            compare_items(items, got, call)
            log.info("%s: %d items verified", call, len(items))

    def _upload(
        self, items: Sequence[MissionItem], mt: int, call: str, progress: Progress | None
    ) -> None:
        n = len(items)
        if n > 0xFFFF:
            raise MavlinkError(MavlinkResult.PROTOCOL, call, f"{n} items is more than 65535")
        link = self._link

        def send_count() -> None:
            link.mav.mission_count_send(*self.target, n, mt)

        send_count()
        highest = -1  # the highest item number sent so far
        tries_left = self.retries
        while True:
            msg = self._wait(
                ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"),
                lambda m: m.mission_type == mt,
                self.step_timeout_s,
            )
            if msg is None:
                if tries_left == 0:
                    what = "MISSION_ACK" if highest == n - 1 else f"request for item {highest + 1}"
                    raise self._timeout(call, what)
                tries_left -= 1
                # Resending the last thing sent makes the vehicle repeat its last request or ACK.
                if highest < 0:
                    send_count()
                else:
                    send_item(link, items[highest], highest, self.target)
                continue
            if msg.get_type() == "MISSION_ACK":
                if msg.type != mavlink.MAV_MISSION_ACCEPTED:
                    raise MavlinkError(
                        mission_result(msg.type),
                        call,
                        self._refused(items, highest, n, msg.type),
                    )
                if highest == n - 1:
                    log.info("%s: %d items accepted", call, n)
                    return
                continue  # a stale or duplicated ACK of an earlier transfer
            seq = int(msg.seq)
            if not 0 <= seq < n:
                log.debug("%s: ignoring a request for item %d of %d", call, seq, n)
                continue
            send_item(link, items[seq], seq, self.target)
            if seq > highest:
                highest = seq
                tries_left = self.retries
                if progress is not None:
                    progress(seq + 1, n)

    @staticmethod
    def _refused(items: Sequence[MissionItem], highest: int, n: int, result: int) -> str:
        name = result_name(result)
        if highest < 0:
            return f"the vehicle refused the count of {n} items ({name})"
        return f"item {highest} ({_command_name(items[highest].command)}) refused with {name}"

    def download(
        self, mission_type: int = MissionType.MISSION, *, progress: Progress | None = None
    ) -> list[MissionItem]:
        """Read the vehicle's mission, geofence or rally points.

        Parameters
        ----------
        mission_type
            A :class:`~uav_planner.vocabulary.MissionType` (mission, fence or rally).
        progress
            Called with ``(items received, items in all)``.

        Returns
        -------
        list of MissionItem
            The items in order.

        Raises
        ------
        MavlinkError
            A step went unanswered through every retry (``TIMEOUT``/``SIGNING``), or the vehicle
            refused (``result`` names why).
        """
        mt = mission_type
        call = f"download({mission_type_name(mt)})"
        link = self._link

        def ask(
            send: Callable[[], None],
            types: tuple[str, ...],
            accept: Callable[[Any], bool],
            what: str,
        ) -> Any:
            send()
            for _ in range(self.retries):
                msg = self._wait((*types, "MISSION_ACK"), accept, self.step_timeout_s)
                if msg is not None:
                    break
                send()
            else:
                msg = self._wait((*types, "MISSION_ACK"), accept, self.step_timeout_s)
            if msg is None:
                raise self._timeout(call, what)
            if msg.get_type() == "MISSION_ACK":
                raise MavlinkError(
                    mission_result(msg.type),
                    call,
                    f"refused while waiting for {what} ({result_name(msg.type)})",
                )
            return msg

        def is_error_ack(m: Any) -> bool:
            return (
                m.get_type() == "MISSION_ACK"
                and m.mission_type == mt
                and m.type != mavlink.MAV_MISSION_ACCEPTED
            )

        count_msg = ask(
            lambda: link.mav.mission_request_list_send(*self.target, mt),
            ("MISSION_COUNT",),
            lambda m: m.mission_type == mt and (m.get_type() == "MISSION_COUNT" or is_error_ack(m)),
            "MISSION_COUNT",
        )
        n = int(count_msg.count)
        items: list[MissionItem] = []
        for seq in range(n):

            def request(s: int = seq) -> None:
                link.mav.mission_request_int_send(*self.target, s, mt)

            def is_item(m: Any, s: int = seq) -> bool:
                return bool(
                    m.mission_type == mt
                    and ((m.get_type() == "MISSION_ITEM_INT" and m.seq == s) or is_error_ack(m))
                )

            msg = ask(request, ("MISSION_ITEM_INT",), is_item, f"item {seq} of {n}")
            items.append(item_from_msg(msg))
            if progress is not None:
                progress(seq + 1, n)
        link.mav.mission_ack_send(*self.target, mavlink.MAV_MISSION_ACCEPTED, mt)
        log.info("%s: %d items", call, n)
        return items

    def clear(self, mission_type: int = MissionType.MISSION) -> None:
        """Clear the vehicle's mission, geofence, rally points or all of them.

        ``mission_type`` (:class:`~uav_planner.vocabulary.MissionType`) picks which; the clear is
        one MISSION_CLEAR_ALL.

        Raises
        ------
        MavlinkError
            No ACK through every retry, or a refusal naming its result.
        """
        mt = mission_type
        call = f"clear({mission_type_name(mt)})"
        for _ in range(self.retries + 1):
            self._link.mav.mission_clear_all_send(*self.target, mt)
            msg = self._wait(("MISSION_ACK",), lambda m: m.mission_type == mt, self.step_timeout_s)
            if msg is None:
                continue
            if msg.type != mavlink.MAV_MISSION_ACCEPTED:
                raise MavlinkError(
                    mission_result(msg.type), call, f"refused with {result_name(msg.type)}"
                )
            return
        raise self._timeout(call, "MISSION_ACK")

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
        self._command(f"command({_command_name(command)})", command, *params)

    def _command(self, call: str, command: int, *params: float) -> None:
        p = [*params, *([0.0] * (7 - len(params)))]
        for confirmation in range(self.retries + 1):
            self._link.mav.command_long_send(*self.target, command, confirmation, *p)
            msg = self._wait(("COMMAND_ACK",), lambda m: m.command == command, self.step_timeout_s)
            if msg is None:
                continue
            if msg.result != ActionResult.MAV_RESULT_ACCEPTED:
                result, detail = _action_result(int(msg.result), command)
                raise ActionError(result, call, detail)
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

    def follow(self, last_seq: int, timeout_s: float) -> Flight:
        """Record the streamed positions until MISSION_ITEM_REACHED for ``last_seq``.

        Parameters
        ----------
        last_seq
            The mission item whose arrival ends the recording.
        timeout_s
            Longest wait, seconds.

        Raises
        ------
        MavlinkError
            ``TIMEOUT`` if ``last_seq`` is not reached within ``timeout_s``.
        """
        positions: list[tuple[float, float, float]] = []
        reached: list[int] = []
        deadline = time.monotonic() + timeout_s
        while True:
            msg = self._wait(
                ("GLOBAL_POSITION_INT", "MISSION_ITEM_REACHED"),
                lambda m: True,
                max(0.0, deadline - time.monotonic()),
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
                if msg.seq == last_seq:
                    return Flight(
                        np.array(positions, dtype=np.float64).reshape(-1, 3), tuple(reached)
                    )


def connect(
    url: str,
    *,
    timeout: float = 10.0,
    signing_key: str | bytes | None = None,
    step_timeout_s: float = 1.5,
    retries: int = 5,
) -> Vehicle:
    """Open a MAVLink link and wait for a vehicle's heartbeat.

    Parameters
    ----------
    url
        A pymavlink connection string: ``udpout:HOST:PORT`` (the vehicle listens), ``udpin:HOST:PORT``
        (we listen), ``tcp:HOST:PORT``, or a serial device ``/dev/ttyACM0,57600``.
    timeout
        How long to wait for the heartbeat, seconds.
    signing_key
        MAVLink 2 signing: a passphrase (its SHA-256 is the key, as MAVProxy's), or 32 raw bytes.
        With a key, everything is signed and unsigned or wrongly signed replies are refused.
    step_timeout_s
        How long each protocol step waits for its answer before trying again, seconds.
    retries
        How many times a step is tried again before it is an error.

    Returns
    -------
    Vehicle
        Connected, with its system/component ids and flavour learned from the heartbeat.

    Raises
    ------
    MavlinkError
        ``CONNECTION_FAILED`` (bad address), ``TIMEOUT`` (no heartbeat), ``SIGNING`` (only
        heartbeats with a bad or missing signature came).
    """
    if not (step_timeout_s > 0 and math.isfinite(step_timeout_s)) or retries < 0:
        raise MavlinkError(
            MavlinkResult.PROTOCOL, f"connect({url})", "step timeout must be > 0 and retries >= 0"
        )
    key = _key(signing_key)
    link = open_link(url, source_system=GCS_SYSTEM_ID, source_component=GCS_COMPONENT_ID)
    try:
        if key is not None:
            enable_signing(link, key)
        deadline = time.monotonic() + timeout
        next_beat = 0.0
        bad = 0
        while time.monotonic() < deadline:
            if time.monotonic() >= next_beat:
                link.mav.heartbeat_send(
                    mavlink.MAV_TYPE_GCS,
                    Autopilot.INVALID,
                    0,
                    0,
                    mavlink.MAV_STATE_ACTIVE,
                )
                next_beat = time.monotonic() + 1.0
            msg = link.recv_match(type=["HEARTBEAT", "BAD_DATA"], blocking=True, timeout=0.05)
            if msg is None:
                continue
            if msg.get_type() == "BAD_DATA":
                bad += "signature" in str(getattr(msg, "reason", ""))
                continue
            if msg.type == mavlink.MAV_TYPE_GCS or msg.autopilot == Autopilot.INVALID:
                continue
            log.info(
                "connected to system %d (autopilot %d) on %s",
                msg.get_srcSystem(),
                msg.autopilot,
                url,
            )
            return Vehicle(
                link,
                url,
                msg,
                step_timeout_s=step_timeout_s,
                retries=retries,
                signed=key is not None,
                vehicle_signs=is_signed(msg),
            )
        if bad:
            raise MavlinkError(
                MavlinkResult.SIGNING,
                f"connect({url})",
                f"{bad} heartbeats with a bad or missing signature refused in {timeout:g} s (wrong signing key?)",
            )
        raise MavlinkError(
            MavlinkResult.TIMEOUT, f"connect({url})", f"no vehicle heartbeat in {timeout:g} s"
        )
    except BaseException:
        link.close()
        raise
