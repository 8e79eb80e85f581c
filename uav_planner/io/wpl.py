"""QGC WPL 110 text files of mission items.

This is the ``.waypoints`` format of QGroundControl, Mission Planner and MAVProxy.

Line 1 is ``QGC WPL 110``; then one tab-separated line per item:
``seq current frame command p1 p2 p3 p4 x/lat y/lon z/alt autocontinue``. Latitude and longitude
are written with 8 decimals, so a file read back gives the same degrees·1e7 integers. Files are
readable by pymavlink's ``mavwp.MAVWPLoader`` (and its fence and rally loaders).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from ..errors import MissionFileError
from ..mission import MissionItem
from ..vocabulary import FENCE_COMMANDS, Command, Frame, MissionType, position_scale
from . import checks
from .atomic import write_text

HEADER = "QGC WPL 110"
_ACCEPTED_HEADERS = ("QGC WPL 110", "QGC WPL 100", "QGC WPL PB 110")
_GLOBAL_FRAMES = frozenset(
    {Frame.GLOBAL, Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_TERRAIN_ALT, Frame.GLOBAL_INT,
     Frame.GLOBAL_RELATIVE_ALT_INT, Frame.GLOBAL_TERRAIN_ALT_INT}
)  # fmt: skip
"""Frames whose z is an altitude in metres."""


def _num(value: float, decimals: int) -> str:
    if math.isnan(value):
        return "nan"
    text = f"{value:.{decimals}f}".rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


def wpl_text(items: Sequence[MissionItem]) -> str:
    """The QGC WPL 110 text of ``items`` (seq = position in the list; item 0 is marked current)."""
    lines = [HEADER]
    for seq, it in enumerate(items):
        scale = position_scale(it.frame)
        xy_decimals = 8 if scale == 1e7 else 5 if scale == 1e4 else 1
        fields = [
            str(seq),
            "1" if seq == 0 else "0",
            str(it.frame),
            str(it.command),
            *(_num(p, 8) for p in (it.param1, it.param2, it.param3, it.param4)),
            _num(it.x / scale, xy_decimals),
            _num(it.y / scale, xy_decimals),
            _num(it.z, 6),
            str(int(it.autocontinue)),
        ]
        lines.append("\t".join(fields))
    return "\n".join(lines) + "\n"


def write_wpl(path: str | Path, items: Sequence[MissionItem]) -> None:
    """Write ``items`` to ``path`` as QGC WPL 110, atomically.

    Parameters
    ----------
    path
        The output file (conventionally ``.waypoints``).
    items
        Mission, fence or rally items; positions in degrees·1e7.
    """
    write_text(Path(path), wpl_text(items))


def _infer_type(path: Path, commands: list[int]) -> int:
    fence = [c in FENCE_COMMANDS for c in commands]
    rally = [c == Command.NAV_RALLY_POINT for c in commands]
    if commands and all(fence):
        return MissionType.FENCE
    if commands and all(rally):
        return MissionType.RALLY
    if any(fence) or any(rally):
        raise MissionFileError(
            path,
            "",
            "mixes fence or rally items with mission items",
            "keep the mission, the fence and the rally points in separate files",
        )
    return MissionType.MISSION


def read_wpl(path: str | Path, mission_type: int | None = None) -> list[MissionItem]:
    """Read a QGC WPL 110 (or 100) file.

    Parameters
    ----------
    path
        The file.
    mission_type
        A :class:`~uav_planner.vocabulary.MissionType`; default: fence if every command is a
        fence item, rally if every command is a rally point, else mission.

    Returns
    -------
    list of MissionItem
        The items in file order; positions as degrees·1e7 (rounded to nearest).

    Raises
    ------
    MissionFileError
        Missing file, wrong header, a malformed line (naming the line and column), items out of
        sequence, mixed item types, or a value that MAVLink cannot carry (a command above
        65 535, a frame above 255, a parameter beyond float32, x/y beyond int32) or out of the
        limits of :mod:`uav_planner.io.checks` (an altitude beyond ±10 km, more than 65 535
        items).
    """
    path = Path(path)
    lines = checks.read_text(path).splitlines()
    if not lines or lines[0].strip() not in _ACCEPTED_HEADERS:
        first = lines[0].strip()[:40] if lines else ""
        raise MissionFileError(
            path,
            "line 1",
            f"expected the header {HEADER!r}, got {first!r}",
            "is it a .waypoints file?",
        )
    rows: list[tuple[int, list[str]]] = [
        (n, line.split())
        for n, line in enumerate(lines[1:], start=2)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    parsed: list[tuple[int, int, int, list[float], float, float, float, bool]] = []
    if len(rows) > checks.MAX_ITEMS:
        raise MissionFileError(
            path, "", f"has {len(rows)} items, more than the {checks.MAX_ITEMS} MAVLink can count"
        )
    for n, cols in rows:
        where = f"line {n}"
        if len(cols) != 12:
            raise MissionFileError(path, where, f"expected 12 columns, got {len(cols)}")
        try:
            seq, _current, frame, command = (int(c) for c in cols[:4])
            autocontinue = int(cols[11])
        except ValueError:
            raise MissionFileError(
                path, where, "seq, current, frame, command and autocontinue must be integers"
            ) from None
        try:
            p = [float(c) for c in cols[4:11]]
        except ValueError:
            raise MissionFileError(path, where, "params, x, y and z must be numbers") from None
        if seq != len(parsed):
            raise MissionFileError(path, where, f"item number {seq}, expected {len(parsed)}")
        checks.integer(path, f"{where} frame", frame, checks.FRAME_RANGE, "MAV_FRAME id")
        checks.integer(path, f"{where} command", command, checks.COMMAND_RANGE, "MAV_CMD id")
        for k, v in enumerate(p[:4]):
            if math.isinf(v):
                raise MissionFileError(path, f"{where} param{k + 1}", f"is {v}, not a number")
            checks.float32(path, f"{where} param{k + 1}", v)
        for name, v in (("x/lat", p[4]), ("y/lon", p[5]), ("z/alt", p[6])):
            if not math.isfinite(v):
                raise MissionFileError(path, where, f"{name} is {v}, not a finite number")
        if frame in _GLOBAL_FRAMES:
            checks.altitude(path, f"{where} z/alt", p[6])
        else:
            checks.float32(path, f"{where} z", p[6])
        scale = position_scale(frame)
        for name, v in (("x/lat", p[4]), ("y/lon", p[5])):
            if not abs(v * scale) < 2**31 - 1:
                raise MissionFileError(
                    path, where, f"item {seq}: {name} {v:g} is out of the int32 range"
                )
        parsed.append((seq, frame, command, p[:4], p[4], p[5], p[6], bool(autocontinue)))
    mt = _infer_type(path, [r[2] for r in parsed]) if mission_type is None else mission_type
    items: list[MissionItem] = []
    for _seq, frame, command, params, x, y, z, autocontinue in parsed:
        scale = position_scale(frame)
        items.append(
            MissionItem(
                command=command,
                frame=frame,
                x=round(x * scale),
                y=round(y * scale),
                z=z,
                param1=params[0],
                param2=params[1],
                param3=params[2],
                param4=params[3],
                autocontinue=autocontinue,
                mission_type=mt,
            )
        )
    return items
