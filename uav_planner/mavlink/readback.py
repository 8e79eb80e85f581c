"""Compare what was uploaded with what the vehicle reads back, as each autopilot stores items.

Autopilots do not keep items verbatim, so a byte-for-byte comparison fails on every real vehicle
and proves nothing. This compares what matters, and follows each autopilot's documented
normalisation (REFERENCE.md §7; ArduPilot's ``AP_Mission::mission_cmd_to_mavlink_int``,
``AC_PolyFence_loader``, ``AP_Rally``; PX4's ``mavlink_mission.cpp``):

- the command and the mission type, exactly;
- the position to 1e-7° (one unit of MISSION_ITEM_INT), for items that have one;
- the altitude in the same reference: the frame's family (absolute 0/5, relative 3/6, terrain
  10/11; ArduPilot answers 0/3/10 for all of them), and z to the autopilot's resolution
  (ArduPilot: truncated to centimetres; rally points to whole metres; fence items carry no z);
- the parameters the autopilot keeps, with a tolerance (float32; ArduPilot keeps whole seconds of
  a Copter WAYPOINT's param1, and only param1 of WAYPOINT and TAKEOFF; PX4 keeps yaw modulo 360°);
- ArduPilot's item 0 is its home: only its command is compared.

The tolerances are each autopilot's :class:`~uav_planner.autopilots.Readback`. Anything else that
differs is a real difference and fails the verification.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..autopilots import Readback
from ..errors import MavlinkError, MavlinkResult
from ..mission import Flavour, MissionItem
from ..vocabulary import (
    CIRCLE_FENCE_COMMANDS,
    FENCE_COMMANDS,
    GLOBAL_FRAMES,
    LOCATION_COMMANDS,
    POLYGON_FENCE_COMMANDS,
    Frame,
    MissionType,
)

_FAMILY: dict[int, str] = {
    Frame.GLOBAL: "absolute",
    Frame.GLOBAL_INT: "absolute",
    Frame.GLOBAL_RELATIVE_ALT: "relative",
    Frame.GLOBAL_RELATIVE_ALT_INT: "relative",
    Frame.GLOBAL_TERRAIN_ALT: "terrain",
    Frame.GLOBAL_TERRAIN_ALT_INT: "terrain",
}
_CM = 0.01


def _close(a: float, b: float, abs_tol: float = 1e-4) -> bool:
    """Equal to float32 precision (NaN equal to NaN)."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return math.isclose(a, b, rel_tol=2e-7, abs_tol=abs_tol)


def _param(kind: str, sent: float, got: float) -> bool:
    """Whether a kept parameter ``got`` is ``sent``, or what it becomes when stored as ``kind``."""
    if _close(sent, got):
        return True  # kept as sent: nothing was lost
    if kind == "whole":
        return _close(float(math.trunc(sent)) if math.isfinite(sent) else 0.0, got)
    if kind == "sign":
        return got == (-1.0 if sent < 0 else 1.0)
    return _close(sent, got)


def _position(sent: MissionItem, got: MissionItem) -> list[str]:
    diffs = []
    if abs(sent.x - got.x) > 1 or abs(sent.y - got.y) > 1:
        diffs.append(f"position {sent.lat:.7f},{sent.lon:.7f} != {got.lat:.7f},{got.lon:.7f}")
    return diffs


def _altitude(sent: MissionItem, got: MissionItem, rules: Readback) -> list[str]:
    want, have = _FAMILY.get(sent.frame), _FAMILY.get(got.frame)
    if want != have:
        return [f"frame {sent.frame} ({want}) != {got.frame} ({have})"]
    ok = _close(sent.z, got.z)
    if not ok and rules.altitude_cm:
        stored = math.trunc(float(np.float32(sent.z) * np.float32(100.0))) * _CM
        ok = abs(stored - got.z) <= 1e-3
    return [] if ok else [f"altitude {sent.z:g} m != {got.z:g} m ({want})"]


def _fence(sent: MissionItem, got: MissionItem) -> list[str]:
    diffs = _position(sent, got)
    if sent.command in POLYGON_FENCE_COMMANDS and int(sent.param1) != int(got.param1):
        diffs.append(f"vertex count {sent.param1:g} != {got.param1:g}")
    if sent.command in CIRCLE_FENCE_COMMANDS and not _close(sent.param1, got.param1, 1e-3):
        diffs.append(f"radius {sent.param1:g} m != {got.param1:g} m")
    return diffs


def _rally(sent: MissionItem, got: MissionItem, rules: Readback) -> list[str]:
    diffs = _position(sent, got)
    want, have = _FAMILY.get(sent.frame), _FAMILY.get(got.frame)
    if want != have:
        diffs.append(f"frame {sent.frame} ({want}) != {got.frame} ({have})")
    if not abs(sent.z - got.z) < rules.rally_altitude_tol_m:
        diffs.append(f"altitude {sent.z:g} m != {got.z:g} m")
    return diffs


def _params(sent: MissionItem, got: MissionItem, rules: Readback) -> list[str]:
    s = (sent.param1, sent.param2, sent.param3, sent.param4)
    g = (got.param1, got.param2, got.param3, got.param4)
    kinds = rules.param_kinds(sent.command)
    diffs = []
    for k, (kind, a, b) in enumerate(zip(kinds, s, g, strict=True)):
        if kind == "yaw" and math.isfinite(a):
            a = a % 360.0
        if kind is not None and not _param("float" if kind == "yaw" else kind, a, b):
            diffs.append(f"param{k + 1} {a:g} != {b:g}")
    return diffs


def readback_differences(
    sent: MissionItem, got: MissionItem, flavour: Flavour, seq: int
) -> list[str]:
    """What differs between item ``seq`` as uploaded and as read back, beyond the normalisation.

    Parameters
    ----------
    sent, got
        The item uploaded and the item the vehicle answered with.
    flavour
        The vehicle's conventions (from its heartbeat).
    seq
        The item's number (ArduPilot's mission item 0 is its home).

    Returns
    -------
    list of str
        One entry per difference that matters, e.g. ``"command 22 != 16"``; empty if none.
    """
    if sent.command != got.command:
        return [f"command {sent.command} != {got.command}"]
    if sent.mission_type != got.mission_type:
        return [f"mission_type {sent.mission_type} != {got.mission_type}"]
    autopilot = flavour.conventions
    rules = autopilot.readback
    if sent.mission_type == MissionType.FENCE or sent.command in FENCE_COMMANDS:
        return _fence(sent, got)
    if sent.mission_type == MissionType.RALLY:
        return _rally(sent, got, rules)
    if autopilot.home_item and seq == 0:
        return []  # home: the vehicle answers with its own
    diffs: list[str] = []
    if sent.command in LOCATION_COMMANDS and (
        sent.frame in GLOBAL_FRAMES or got.frame in GLOBAL_FRAMES
    ):
        diffs += _position(sent, got) + _altitude(sent, got, rules)
    elif rules.keeps_frame and (sent.frame, sent.x, sent.y) != (got.frame, got.x, got.y):
        diffs.append(f"frame/x/y {sent.frame}/{sent.x}/{sent.y} != {got.frame}/{got.x}/{got.y}")
    diffs += _params(sent, got, rules)
    if rules.keeps_autocontinue and sent.autocontinue != got.autocontinue:
        diffs.append(f"autocontinue {sent.autocontinue} != {got.autocontinue}")
    return diffs


def verify_readback(
    sent: Sequence[MissionItem], got: Sequence[MissionItem], call: str, flavour: Flavour
) -> None:
    """Raise unless ``got`` (read back) matches ``sent`` item by item, as :func:`readback_differences`.

    Raises
    ------
    MavlinkError
        ``VERIFY_MISMATCH`` naming the first item that differs, or the counts.
    """
    if len(sent) != len(got):
        raise MavlinkError(
            MavlinkResult.VERIFY_MISMATCH,
            call,
            f"uploaded {len(sent)} items but the vehicle holds {len(got)}",
        )
    for seq, (a, b) in enumerate(zip(sent, got, strict=True)):
        diffs = readback_differences(a, b, flavour, seq)
        if diffs:
            raise MavlinkError(
                MavlinkResult.VERIFY_MISMATCH, call, f"item {seq} differs: {'; '.join(diffs)}"
            )
