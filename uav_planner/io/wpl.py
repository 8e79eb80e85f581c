"""QGC WPL 110 text files of mission items.

This is the ``.waypoints`` format of QGroundControl, Mission Planner and MAVProxy.

Line 1 is ``QGC WPL 110``; then one line per item:
``seq current frame command p1 p2 p3 p4 x/lat y/lon z/alt autocontinue``. Latitude and longitude
are written with 8 decimals, so a file read back gives the same degrees·1e7 integers. Files are
readable by pymavlink's ``mavwp.MAVWPLoader`` (and its fence and rally loaders).

The reader takes the files those tools load, as they load them: fields split on any whitespace
(tabs, runs of spaces), CRLF line ends, ``#`` comments (whole lines anywhere, before the header
too, and after a row's fields), ``nan`` in any case. Rows are read in file order whatever their
numbers say (numbered from 1 without a home row, duplicated or skipped numbers), as Mission
Planner and pymavlink renumber them; the renumbering is a note of :func:`read_wpl_file`. A fence
file may start with a home row (Mission Planner saves one) before its fence items. pymavlink's
older ``QGC WPL 100`` layout (13 fields) is read too.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from ..errors import MissionFileError
from ..mission import MissionItem
from ..vocabulary import FENCE_COMMANDS, Command, Frame, MissionType, position_scale
from . import checks
from .atomic import write_text

HEADER = "QGC WPL 110"
_V100 = "QGC WPL 100"
_V120 = "QGC WPL 120"
"""QGroundControl's own WPL version: the 110 layout without a home row (QGC reads it; Mission
Planner and MAVProxy do not)."""
_GLOBAL_FRAMES = frozenset(
    {Frame.GLOBAL, Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_TERRAIN_ALT, Frame.GLOBAL_INT,
     Frame.GLOBAL_RELATIVE_ALT_INT, Frame.GLOBAL_TERRAIN_ALT_INT}
)  # fmt: skip
"""Frames whose z is an altitude in metres."""

HOME_CIRCLE_INCLUSION = 5005
"""MAV_CMD_NAV_FENCE_HOME_CIRCLE_INCLUSION (MAVLink ``development.xml``, work in progress): a fence
circle the vehicle must stay in, centred on home and moving with it; ``param1`` is its radius in
metres, x/y are unused. ArduPilot's fence loader takes it (its ``HomeCircleInclusionFence``
autotests); it is a fence item, never a mission item."""

FENCE_FILE_COMMANDS = FENCE_COMMANDS | {HOME_CIRCLE_INCLUSION}
"""Every command a fence file's items may carry."""

_V110_FIELDS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11)
_V100_FIELDS = (0, 7, 1, 2, 5, 6, 3, 4, 9, 8, 10, 12)
"""Where seq, current, frame, command, p1-p4, x, y, z and autocontinue stand in a row of each
version (pymavlink's ``_read_waypoints_v110`` and ``_v100``)."""

_V100_COMMANDS = {2: 22, 3: 20, 4: 21, 24: 22, 26: 21, 25: 16, 27: 17}
"""A WPL 100 row's action → MAV_CMD (pymavlink's table)."""


@dataclass(frozen=True)
class WplRow:
    """One item row of a WPL file.

    Attributes
    ----------
    line
        Its line number in the file, from 1.
    seq
        The number the file gives it.
    text
        The row as written (without its line end); ``None`` for a WPL 100 row, whose layout a
        written (110) file does not keep.
    item
        Its content; the frame as in the file, positions in degrees·1e7.
    """

    line: int
    seq: int
    text: str | None
    item: MissionItem


@dataclass(frozen=True)
class WplFile:
    """What :func:`read_wpl_file` read.

    Attributes
    ----------
    mission_type
        The items' MAV_MISSION_TYPE.
    rows
        The rows in file order, the home row (if any) first.
    home
        Whether ``rows[0]`` is a home row: ``seq`` 0 with NAV_WAYPOINT in frame GLOBAL
        (:func:`~uav_planner.items.is_home_item`), or command 0 (Mission Planner's home row; a
        position of 0/0 means none). In a fence or rally file it is no fence or rally item.
    notes
        What was read differently from what the file says, one line each.
    """

    mission_type: int
    rows: tuple[WplRow, ...]
    home: bool
    notes: tuple[str, ...]

    @property
    def items(self) -> list[MissionItem]:
        """The items to upload: every row's, but a fence or rally file's home row."""
        skip = self.home and self.mission_type != MissionType.MISSION
        return [r.item for r in self.rows[1 if skip else 0 :]]


def _num(value: float, decimals: int) -> str:
    if math.isnan(value):
        return "nan"
    text = f"{value:.{decimals}f}".rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


def wpl_row(seq: int, item: MissionItem) -> str:
    """One QGC WPL 110 row (tab-separated) of ``item`` at ``seq``; item 0 is marked current."""
    scale = position_scale(item.frame)
    xy_decimals = 8 if scale == 1e7 else 5 if scale == 1e4 else 1
    fields = [
        str(seq),
        "1" if seq == 0 else "0",
        str(item.frame),
        str(item.command),
        *(_num(p, 8) for p in (item.param1, item.param2, item.param3, item.param4)),
        _num(item.x / scale, xy_decimals),
        _num(item.y / scale, xy_decimals),
        _num(item.z, 6),
        str(int(item.autocontinue)),
    ]
    return "\t".join(fields)


def wpl_text(items: Sequence[MissionItem]) -> str:
    """The QGC WPL 110 text of ``items`` (seq = position in the list; item 0 is marked current)."""
    return "\n".join([HEADER, *(wpl_row(seq, it) for seq, it in enumerate(items))]) + "\n"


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
    fence = [c in FENCE_FILE_COMMANDS for c in commands]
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


def field_spans(text: str) -> list[tuple[int, int]]:
    """``(start, end)`` of each whitespace-separated field of a row, up to a ``#`` comment."""
    spans = []
    for m in re.finditer(r"\S+", text):
        if m.group().startswith("#"):
            break
        spans.append(m.span())
    return spans


def parse_row(path: Path, n: int, text: str, version: str = HEADER) -> tuple[int, int, MissionItem]:
    """``(seq, current, item)`` of the row ``text`` at line ``n``, checked.

    The item's ``mission_type`` is MISSION; its frame is as the file gives it.

    Raises
    ------
    MissionFileError
        A malformed row (naming line ``n``) or a value MAVLink cannot carry.
    """
    where = f"line {n}"
    cols = [text[a:b] for a, b in field_spans(text)]
    want = 13 if version == _V100 else 12
    if len(cols) != want:
        raise MissionFileError(path, where, f"expected {want} columns, got {len(cols)}")
    at = _V100_FIELDS if version == _V100 else _V110_FIELDS
    f = [cols[k] for k in at]
    try:
        seq, current, frame, command, autocontinue = (int(f[k]) for k in (0, 1, 2, 3, 11))
    except ValueError:
        raise MissionFileError(
            path, where, "seq, current, frame, command and autocontinue must be integers"
        ) from None
    try:
        p = [float(c) for c in f[4:11]]
    except ValueError:
        raise MissionFileError(path, where, "params, x, y and z must be numbers") from None
    if version == _V100:
        if command not in _V100_COMMANDS:
            raise MissionFileError(path, where, f"unknown WPL 100 action {command}")
        command = _V100_COMMANDS[command]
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
    item = MissionItem(
        command=command,
        frame=frame,
        x=round(p[4] * scale),
        y=round(p[5] * scale),
        z=p[6],
        param1=p[0],
        param2=p[1],
        param3=p[2],
        param4=p[3],
        autocontinue=bool(autocontinue),
    )
    return seq, current, item


def _header(path: Path, lines: list[str]) -> tuple[str, int]:
    """The header and the index of the line after it (blank and ``#`` lines may come first)."""
    k = next((k for k, s in enumerate(lines) if s.strip() and not s.lstrip().startswith("#")), 0)
    first = lines[k].strip() if lines else ""
    if first not in (HEADER, _V100, _V120):
        raise MissionFileError(
            path,
            f"line {k + 1}",
            f"expected the header {HEADER!r}, got {first[:40]!r}",
            "is it a .waypoints file?",
        )
    return first, k + 1


def _is_home(row: WplRow) -> bool:
    it = row.item
    if row.seq != 0:
        return False
    return it.command == 0 or (
        it.command == Command.NAV_WAYPOINT and it.frame in (Frame.GLOBAL, Frame.GLOBAL_INT)
    )


def _numbering_note(rows: Sequence[WplRow]) -> str | None:
    """The note for rows not numbered consecutively from the first row's number."""
    first = rows[0].seq
    bad = next((k for k, r in enumerate(rows) if r.seq != first + k), None)
    if bad is None:
        return None
    row = rows[bad]
    return (
        f"line {row.line}: numbered {row.seq} where {first + bad} follows; the items are read in "
        f"file order and numbered {first}..{first + len(rows) - 1}"
    )


def read_wpl_file(path: str | Path, mission_type: int | None = None) -> WplFile:
    """Read a QGC WPL 110 (or 100) file: its rows, home row and notes.

    Parameters
    ----------
    path
        The file.
    mission_type
        A :class:`~uav_planner.vocabulary.MissionType`; default: fence if every item but a home
        row is a fence item (:data:`FENCE_FILE_COMMANDS`), rally if every one is a rally point,
        else mission.

    Returns
    -------
    WplFile
        The rows in file order, whether the first is a home row, and notes: renumbered items,
        waypoint rows before a fence's items (not fence items, so not read as such).

    Raises
    ------
    MissionFileError
        Missing file, wrong header, a malformed line (naming the line and column), mixed item
        types, or a value that MAVLink cannot carry (a command above 65 535, a frame above 255,
        a parameter beyond float32, x/y beyond int32) or out of the limits of
        :mod:`uav_planner.io.checks` (an altitude beyond ±10 km, more than 65 535 items).
    """
    path = Path(path)
    lines = checks.read_text(path).splitlines()
    version, start = _header(path, lines)
    texts = [
        (n, line)
        for n, line in enumerate(lines[start:], start=start + 1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if len(texts) > checks.MAX_ITEMS:
        raise MissionFileError(
            path, "", f"has {len(texts)} items, more than the {checks.MAX_ITEMS} MAVLink can count"
        )
    rows: list[WplRow] = []
    for n, text in texts:
        seq, _current, item = parse_row(path, n, text, version)
        rows.append(WplRow(n, seq, None if version == _V100 else text, item))
    home = bool(rows) and version != _V120 and _is_home(rows[0])
    notes: list[str] = []
    if rows and (note := _numbering_note(rows)) is not None:
        notes.append(note)
    mt = mission_type
    if mt is None:
        # A fence or rally file may hold waypoint rows after its home row, before its items
        # (seen from Mission Planner at home). They are no fence or rally items.
        lead = 0
        if home:
            lead = next(
                (k for k, r in enumerate(rows[1:], 1) if r.item.command != Command.NAV_WAYPOINT),
                len(rows),
            )
        mt = _infer_type(path, [r.item.command for r in rows[lead:]])
        if mt == MissionType.MISSION:
            mt = _infer_type(path, [r.item.command for r in rows])
        elif lead > 1:
            extra = rows[1:lead]
            notes.append(
                f"line {extra[0].line}: {len(extra)} waypoint row(s) before the "
                f"{'fence' if mt == MissionType.FENCE else 'rally'} items are no "
                f"{'fence' if mt == MissionType.FENCE else 'rally'} items, so they are not read"
            )
            rows = rows[:1] + rows[lead:]
    rows = [replace(r, item=replace(r.item, mission_type=mt)) for r in rows]
    return WplFile(mt, tuple(rows), home, tuple(notes))


def read_wpl(path: str | Path, mission_type: int | None = None) -> list[MissionItem]:
    """Read a QGC WPL 110 (or 100) file.

    Parameters
    ----------
    path
        The file.
    mission_type
        A :class:`~uav_planner.vocabulary.MissionType`; default: fence if every command is a
        fence item, rally if every command is a rally point, else mission (a home row before a
        fence's or rally's items does not count).

    Returns
    -------
    list of MissionItem
        The items in file order (a mission's home row included; a fence's or rally's home row
        left out, as it is none of theirs); positions as degrees·1e7 (rounded to nearest).

    Raises
    ------
    MissionFileError
        As :func:`read_wpl_file`.
    """
    return read_wpl_file(path, mission_type).items
