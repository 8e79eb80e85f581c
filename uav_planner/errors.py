"""Typed errors. Every failure the user can cause or meet is one of these, never a traceback.

The CLI prints ``str(error)`` on one line and exits with :attr:`UavPlannerError.exit_code`.
"""

from __future__ import annotations

from enum import IntEnum
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink


class UavPlannerError(Exception):
    """Base class of every error this package raises on purpose."""

    exit_code: int = 1


class MissionError(UavPlannerError):
    """A mission is not usable: bad geometry, start or goal blocked, values out of range.

    Parameters
    ----------
    where
        The feature or field at fault, e.g. ``"no_fly[3]"`` or ``"geoFence.polygons[0]"``.
    what
        What is wrong with it.
    hint
        How to fix it (optional).
    """

    exit_code = 2

    def __init__(self, where: str, what: str, hint: str = "") -> None:
        self.where = where
        self.what = what
        self.hint = hint
        super().__init__(self._text())

    def _text(self) -> str:
        text = f"{self.where}: {self.what}" if self.where else self.what
        return f"{text} ({self.hint})" if self.hint else text


class MissionFileError(MissionError):
    """A mission file cannot be read or describes an unusable mission; names the file.

    Parameters
    ----------
    path
        The file at fault.
    where, what, hint
        As for :class:`MissionError`.
    """

    def __init__(self, path: str | Path, where: str, what: str, hint: str = "") -> None:
        self.path = Path(path)
        super().__init__(where, what, hint)

    def _text(self) -> str:
        from .io.checks import file_name  # imported late: io.checks raises these errors

        return f"{file_name(self.path)}: {super()._text()}"

    @classmethod
    def wrap(cls, path: str | Path, error: MissionError) -> MissionFileError:
        """Attach a file name to a :class:`MissionError` raised while checking its mission."""
        return cls(path, error.where, error.what, error.hint)


class PlanningError(UavPlannerError):
    """Planning could not produce a safe path (invalid request, or a safety check failed)."""


class OptionsError(PlanningError, ValueError):
    """An option is out of range or would make a result too large; bad input (exit code 2).

    Raised by the options dataclasses when they are built (NaN, infinities, values below their
    bounds) and by planning when an option would need unbounded memory on the map at hand (a
    node grid or a densified route too large); the message names the option. It is also a
    :class:`ValueError`, as a dataclass's validation error usually is.
    """

    exit_code = 2


class OutputError(UavPlannerError):
    """An output path cannot be used (a folder, not writable, the input itself); exit code 2.

    Parameters
    ----------
    path
        The output at fault.
    what
        What is wrong with it.
    """

    exit_code = 2

    def __init__(self, path: str | Path, what: str) -> None:
        from .io.checks import file_name  # imported late: io.checks raises these errors

        self.path = Path(path)
        self.what = what
        super().__init__(f"{file_name(path)}: {what}")


class ModelError(UavPlannerError):
    """A heatmap model file is missing, corrupt or of the wrong shape; bad input (exit code 2)."""

    exit_code = 2


class MavlinkResult(IntEnum):
    """Why a MAVLink operation failed: MAV_MISSION_RESULT values plus link-level failures."""

    MAV_MISSION_ACCEPTED = 0
    MAV_MISSION_ERROR = 1
    MAV_MISSION_UNSUPPORTED_FRAME = 2
    MAV_MISSION_UNSUPPORTED = 3
    MAV_MISSION_NO_SPACE = 4
    MAV_MISSION_INVALID = 5
    MAV_MISSION_INVALID_PARAM1 = 6
    MAV_MISSION_INVALID_PARAM2 = 7
    MAV_MISSION_INVALID_PARAM3 = 8
    MAV_MISSION_INVALID_PARAM4 = 9
    MAV_MISSION_INVALID_PARAM5_X = 10
    MAV_MISSION_INVALID_PARAM6_Y = 11
    MAV_MISSION_INVALID_PARAM7 = 12
    MAV_MISSION_INVALID_SEQUENCE = 13
    MAV_MISSION_DENIED = 14
    MAV_MISSION_OPERATION_CANCELLED = 15
    TIMEOUT = 1000
    CONNECTION_FAILED = 1001
    VERIFY_MISMATCH = 1002
    SIGNING = 1003
    PROTOCOL = 1004


def _failed(call: str, result: IntEnum, detail: str) -> str:
    """The one line of a failed vehicle operation: ``"{call} failed: {RESULT}[: {detail}]"``."""
    text = f"{call} failed: {result.name}"
    return f"{text}: {detail}" if detail else text


class MavlinkError(UavPlannerError):
    """A MAVLink operation failed.

    Parameters
    ----------
    result
        Why it failed.
    call
        The operation that failed, e.g. ``"upload(mission)"``.
    detail
        What happened, e.g. which item was refused.
    stored
        For a failed upload: how many of its items the vehicle is known to have taken (it asked
        for the one after each), 0 when it asked only for the first; None when it asked for none
        (the count was refused or went unanswered) or for other operations. ArduPilot keeps the
        items it took in its mission or rally points (see
        :meth:`~uav_planner.autopilots.Conventions.stored_as_received`); PX4 drops them.
    """

    def __init__(
        self, result: MavlinkResult, call: str, detail: str = "", *, stored: int | None = None
    ) -> None:
        self.result = result
        self.call = call
        self.detail = detail
        self.stored = stored
        super().__init__(_failed(call, result, detail))


class LinkError(MavlinkError):
    """A link cannot be opened as given: a malformed address, no such serial device, a bad id.

    Bad input (exit code 2); its result is ``CONNECTION_FAILED``.

    Parameters
    ----------
    call
        The operation, e.g. ``"connect(/dev/ttyACM0,57600)"``.
    detail
        What is wrong and how to fix it.
    """

    exit_code = 2

    def __init__(self, call: str, detail: str) -> None:
        super().__init__(MavlinkResult.CONNECTION_FAILED, call, detail)


class ActionResult(IntEnum):
    """How a vehicle answered a command (COMMAND_ACK.result): the MAV_RESULT values."""

    MAV_RESULT_ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
    MAV_RESULT_TEMPORARILY_REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    MAV_RESULT_DENIED = mavlink.MAV_RESULT_DENIED
    MAV_RESULT_UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
    MAV_RESULT_FAILED = mavlink.MAV_RESULT_FAILED
    MAV_RESULT_IN_PROGRESS = mavlink.MAV_RESULT_IN_PROGRESS
    MAV_RESULT_COMMAND_LONG_ONLY = mavlink.MAV_RESULT_COMMAND_LONG_ONLY
    MAV_RESULT_COMMAND_INT_ONLY = mavlink.MAV_RESULT_COMMAND_INT_ONLY


class ActionError(UavPlannerError):
    """A vehicle refused a command (arm, mission start, set current item …).

    A command that gets no answer at all is a :class:`MavlinkError` (``TIMEOUT`` or ``SIGNING``),
    as every unanswered wait on a link is.

    Parameters
    ----------
    result
        The vehicle's answer.
    call
        The operation that failed, e.g. ``"arm()"``.
    detail
        What happened, e.g. which command was refused.
    """

    def __init__(self, result: ActionResult, call: str, detail: str = "") -> None:
        self.result = result
        self.call = call
        self.detail = detail
        super().__init__(_failed(call, result, detail))
