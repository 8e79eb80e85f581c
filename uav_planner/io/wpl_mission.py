"""A WPL 110 mission file as a :class:`~uav_planner.mission.Mission`, and back.

Row 0 of an ArduPilot file is home (:attr:`~uav_planner.io.wpl.WplFile.home`): it sets
:attr:`Mission.home <uav_planner.mission.Mission.home>` and is kept as
:attr:`MissionInfo.home_row <uav_planner.mission.MissionInfo.home_row>`, never as an entry. Every
other row is an :class:`~uav_planner.mission.Entry` in file order, labelled ``"item S (line N)"`` (its number and line in the file), its raw
text kept. Frames 0/3/10 become the MISSION_ITEM_INT frames 5/6/11, as for a ``.plan``. A
DO_JUMP's target is converted from the file's numbering (rows in file order, numbered from the
first row's number, home included) to the index of the entry, and back on writing.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from ..errors import MissionFileError
from ..items import home_item
from ..mission import DEFAULT_CLEARANCE_M, Entry, Mission, MissionInfo, MissionItem
from ..track import jump_target
from ..vocabulary import Autopilot, Command, MissionType
from . import checks
from .atomic import write_text
from .qgc_items import FILE_FRAME as _FILE_FRAME
from .qgc_items import ITEM_FRAME as _ITEM_FRAME
from .qgc_plan import _altitude
from .wpl import HEADER, WplRow, field_spans, parse_row, read_wpl_file, wpl_row


def read_wpl_mission(path: str | Path) -> Mission:
    """Read a WPL mission file as a :class:`~uav_planner.mission.Mission`.

    Parameters
    ----------
    path
        A QGC WPL 110 (or 100) mission file.

    Returns
    -------
    Mission
        Home from the home row, else (noted) the first positioned item, with the home row's
        altitude as ``home_amsl_m`` (0 without one); the entries in file order; the goal at the
        last positioned entry (home if none); the altitude as a ``.plan``'s; the default
        clearance (``clearance_source`` ``"default"``); ``info`` with format ``"wpl"``, firmware
        type 3 (ArduPilot), the raw home row and the reader's notes.

    Raises
    ------
    MissionFileError
        The file is no WPL mission (a fence or rally file, naming which), a row is malformed, an
        item is out of range, no item has a position, or a DO_JUMP lands outside the file.
    """
    path = Path(path)
    wf = read_wpl_file(path)
    if wf.mission_type == MissionType.FENCE:
        raise MissionFileError(
            path, "", "is a fence file (fence items only), not a mission", "pass it with --no-fly"
        )
    if wf.mission_type == MissionType.RALLY:
        raise MissionFileError(path, "", "is a rally point file (rally items only), not a mission")
    notes = list(wf.notes)
    rows = wf.rows[1:] if wf.home else wf.rows
    first_seq = wf.rows[0].seq if wf.rows else 0
    offset = first_seq + (1 if wf.home else 0)  # the number of entry 0
    entries: list[Entry] = []
    for row in rows:
        item = replace(row.item, frame=_ITEM_FRAME.get(row.item.frame, row.item.frame))
        where = f"line {row.line}"
        if item.has_position:
            checks.latlon(path, where, item.lat, item.lon)
        if item.command == Command.DO_JUMP:
            target = item.param1
            index = int(target) - offset if math.isfinite(target) and target == int(target) else -1
            if not 0 <= index < len(rows):
                raise MissionFileError(
                    path,
                    where,
                    f"a DO_JUMP to item {target:g}, which is no mission item of the file "
                    f"(items {offset}..{offset + len(rows) - 1})",
                    "make it jump to one of the file's items",
                )
            item = replace(item, param1=float(index))
        entries.append(Entry(item, label=f"item {row.seq} ({where})", raw=row.text))
    positioned = [(i, e.item) for i, e in enumerate(entries) if e.item.has_position]
    home_row = wf.rows[0] if wf.home else None
    if home_row is not None and (home_row.item.x, home_row.item.y) != (0, 0):
        hi = home_row.item
        home = checks.latlon(path, f"line {home_row.line}", hi.lat, hi.lon)
        home_amsl = hi.z
    else:
        if not positioned:  # nothing to route: the mission is written back as it is
            what = "holds no items" if not rows else "gives no position"
            notes.append(f"the file {what}: there is no leg to route")
            return _mission(path, entries, (0.0, 0.0), 0.0, (0.0, 0.0), home_row, notes)
        first = entries[positioned[0][0]]
        home, home_amsl = (first.item.lat, first.item.lon), 0.0
        why = "its home row has no position" if home_row is not None else "it has no home row"
        notes.append(
            f"{why}: home is the first positioned item ({first.label}), at an unknown AMSL "
            "altitude (0 m)"
        )
    goal = (positioned[-1][1].lat, positioned[-1][1].lon) if positioned else home
    return _mission(path, entries, home, home_amsl, goal, home_row, notes)


def _mission(
    path: Path,
    entries: list[Entry],
    home: tuple[float, float],
    home_amsl: float,
    goal: tuple[float, float],
    home_row: WplRow | None,
    notes: list[str],
) -> Mission:
    positioned = [(i, e.item) for i, e in enumerate(entries) if e.item.has_position]
    return Mission(
        name=checks.printable(path.stem, checks.MAX_NAME_CHARS),
        home=home,
        goal=goal,
        altitude_m=_altitude(positioned, home_amsl),
        clearance_m=DEFAULT_CLEARANCE_M,
        origin=(home[0], home[1], 0.0),
        home_amsl_m=home_amsl,
        entries=tuple(entries),
        info=MissionInfo(
            format="wpl",
            firmware_type=Autopilot.ARDUPILOTMEGA,
            home_row=_home_text(home_row),
            notes=tuple(notes),
        ),
        clearance_source="default",
    )


def _home_text(row: WplRow | None) -> str | None:
    """A home row's text: as written, or (a WPL 100 row) as a WPL 110 row."""
    if row is None:
        return None
    return row.text if row.text is not None else wpl_row(0, row.item)


def _splice(text: str, values: dict[int, str]) -> str:
    """``text`` with its fields ``k`` (0-based) replaced by ``values[k]``, spacing kept."""
    out, at = [], 0
    for k, (a, b) in enumerate(field_spans(text)):
        if k in values:
            out += [text[at:a], values[k]]
            at = b
    return "".join([*out, text[at:]])


def _same(a: MissionItem, b: MissionItem) -> bool:
    """Whether two items are equal, NaN equal to NaN."""
    fa, fb = (
        (it.command, it.frame, it.x, it.y, it.z, it.param1, it.param2, it.param3, it.param4,
         it.autocontinue, it.mission_type)
        for it in (a, b)
    )  # fmt: skip
    return all(u == v or (u != u and v != v) for u, v in zip(fa, fb, strict=True))


def _file_item(item: MissionItem) -> MissionItem:
    """``item`` in the frame a WPL file writes (0/3/10 for the INT frames 5/6/11)."""
    return replace(item, frame=_FILE_FRAME.get(item.frame, item.frame))


def _renumbered(raw: str, seq: int, jump_seq: int | None) -> str:
    """``raw`` at ``seq`` (and jumping to ``jump_seq``), every field that stays written as it was.

    The ``current`` flag is kept as the file had it (Mission Planner marks home, MAVProxy
    none): a mission written back unchanged is the same text.
    """
    fields = raw.split()
    values: dict[int, str] = {}
    if int(fields[0]) != seq:
        values[0] = str(seq)
    if jump_seq is not None and float(fields[4]) != jump_seq:
        values[4] = str(jump_seq)
    return _splice(raw, values) if values else raw


def _row(path: Path, seq: int, entry: Entry, item: MissionItem, jump_seq: int | None) -> str:
    """The row of ``entry`` at ``seq``: its raw text while ``item`` is what it says, else new."""
    if entry.raw is not None:
        _, _, kept = parse_row(path, 0, entry.raw)
        kept = replace(kept, frame=_ITEM_FRAME.get(kept.frame, kept.frame))
        if jump_seq is not None:
            kept = replace(kept, param1=item.param1)
        if _same(kept, item):
            return _renumbered(entry.raw, seq, jump_seq)
    if jump_seq is not None:
        item = replace(item, param1=float(jump_seq))
    return wpl_row(seq, _file_item(item))


def write_wpl_mission(path: str | Path, mission: Mission) -> None:
    """Write ``mission`` as a QGC WPL 110 file (ArduPilot's layout: home at row 0), atomically.

    Row 0 is the input's home row (:attr:`MissionInfo.home_row
    <uav_planner.mission.MissionInfo.home_row>`), else one made from home and its AMSL altitude
    (:func:`~uav_planner.items.home_item`). Each entry follows at seq 1, 2 …: an entry whose item
    is what its raw row says (a DO_JUMP's target aside) is written as that row, only its number,
    current flag and jump target changed; any other (an inserted waypoint) is a new row. A
    DO_JUMP's target entry index becomes that entry's seq.

    Parameters
    ----------
    path
        The output file.
    mission
        The mission; its entries are written.

    Raises
    ------
    MissionFileError
        A DO_JUMP's target is no entry of the mission (naming the item); nothing is written.
    """
    path = Path(path)
    home = mission.info.home_row
    lines = [
        HEADER,
        _renumbered(home, 0, None)
        if home is not None
        else wpl_row(0, _file_item(home_item(mission))),
    ]
    count = len(mission.entries)
    for k, entry in enumerate(mission.entries):
        item = entry.item
        jump_seq = None
        if item.command == Command.DO_JUMP:
            target = jump_target(entry, count)
            if target is None:
                raise MissionFileError(
                    path,
                    entry.label or f"entry {k}",
                    f"a DO_JUMP to entry {item.param1:g}, which is not in the mission "
                    f"(entries 0..{count - 1})",
                )
            jump_seq = target + 1
        lines.append(_row(path, k + 1, entry, item, jump_seq))
    write_text(path, "\n".join(lines) + "\n")
