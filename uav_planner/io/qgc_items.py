"""The mission items of a QGroundControl ``.plan``: reading every form QGC loads, and writing.

A ``SimpleItem`` is read in the three forms QGroundControl's ``MissionItem::load`` takes:

- the current one: ``params`` holds 7 values ``[p1, p2, p3, p4, lat, lon, alt]``;
- the older one: ``params`` holds 4 values beside ``coordinate: [lat, lon, alt]``;
- the first one: ``param1`` .. ``param4`` beside ``coordinate``, with ``type`` ``"missionItem"``
  or ``"SimpleItem"`` (a ``null`` parameter is 0 there, as QGC reads it).

``type``, ``command``, ``frame`` and ``autoContinue`` are required, as QGC requires them (its keys
are case-sensitive: a file with ``Command``/``Params`` keys is refused as QGC refuses it).
``AltitudeMode``, ``Altitude`` and ``AMSLAltAboveTerrain`` are kept on the entry. With
``AltitudeMode`` 3 ("calculated above terrain") QGC saves ``params[6]`` as ``null`` until it has
terrain data: the height is in ``Altitude``; ``AMSLAltAboveTerrain``, when given, is the item's
AMSL altitude, else the item's ``z`` stays NaN.

Complex items: a ``survey`` (versions 4 and 5) and a ``CorridorScan`` hold the simple items QGC
generated in ``TransectStyleComplexItem.Items`` (what QGC uploads and MAVSDK's importer reads);
they are read as entries of that group. A ``StructureScan``, ``fwLandingPattern`` or
``vtolLandingPattern`` holds only its parameters (QGC generates its items when it loads the
plan), and an old survey (versions 2 and 3) none either: each is refused with a line naming it.

DO_JUMP's ``param1`` in the file is the ``doJumpId`` of its target; in the entries it is the
target's index (QGC looks the id up among the top-level simple items).

A survey this package planned anew around the zones is written as its simple items (a complex
item would make QGC generate its pattern again, through the zones); :func:`write_items` gives,
for each, a record for the plan's ``uavPlanner.surveys`` list::

    {"first": 3, "count": 57, "check": "9f2c…", "complexItem": {…the survey, verbatim…}}

``first`` is the index in ``mission.items`` of its first simple item, ``count`` how many there
are, ``check`` :func:`items_check` of them. :func:`restore_replanned` reads the records back: the
simple items become the group of that complex item again (flagged
:attr:`~uav_planner.mission.ComplexItem.replanned`), so the file reads as the same survey. Where
the items no longer match the record (edited since), they stay plain items and a note says so.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import MissionFileError
from ..mission import ComplexItem, Entry, MissionItem, deg_e7
from ..vocabulary import INT_FRAMES, Command, Frame
from . import checks

if TYPE_CHECKING:
    from ..planning.camera import CameraCalc
    from ..planning.survey import SurveyOptions

ITEM_FRAME: dict[int, int] = INT_FRAMES
"""``.plan`` frame → the MISSION_ITEM_INT frame it is uploaded with."""

FILE_FRAME: dict[int, int] = {v: k for k, v in ITEM_FRAME.items()}
"""MISSION_ITEM_INT frame → the frame QGroundControl writes in a ``.plan``."""

ALTITUDE_MODE: dict[int, int] = {
    Frame.GLOBAL: 2,  # Absolute
    Frame.GLOBAL_RELATIVE_ALT: 1,  # Relative
    Frame.GLOBAL_TERRAIN_ALT: 4,  # TerrainFrame
}
"""``.plan`` frame → QGroundControl's ``AltitudeMode`` for items with a position."""

CALC_ABOVE_TERRAIN = 3
"""QGroundControl's ``AltitudeMode`` "calculated above terrain": ``params[6]`` may be null."""

_SURVEY_VERSIONS = range(2, 6)
"""The survey versions QGroundControl loads; 2 and 3 hold no items (QGC generates them)."""

_GENERATED = {
    "StructureScan": "a structure scan (StructureScan)",
    "fwLandingPattern": "a fixed-wing landing pattern (fwLandingPattern)",
    "vtolLandingPattern": "a VTOL landing pattern (vtolLandingPattern)",
}
"""Complex items that save only their parameters: QGC generates their items on loading."""

_RESAVE = "open the plan in QGroundControl and save it again"


@dataclass(frozen=True)
class PlanItems:
    """The items of a ``.plan``'s ``mission.items``.

    Attributes
    ----------
    entries
        Every item in file order, DO_JUMP targets as entry indices.
    complex_items
        The complex items the entries name by ``group``.
    """

    entries: tuple[Entry, ...]
    complex_items: tuple[ComplexItem, ...]


def read_items(path: Path, section: dict[str, Any]) -> PlanItems:
    """Read ``mission.items`` (``section`` is the ``mission`` object).

    Raises
    ------
    MissionFileError
        An item QGroundControl would not load, a complex item whose items the file does not
        hold, or a DO_JUMP whose ``doJumpId`` names no simple item.
    """
    raws = checks.array(path, "mission.items", section.get("items", []), checks.MAX_ITEMS)
    entries: list[Entry] = []
    complex_items: list[ComplexItem] = []
    jump_ids: dict[int, int] = {}  # doJumpId of a top-level simple item -> its entry index
    for i, raw in enumerate(raws):
        where = f"mission.items[{i}]"
        if not isinstance(raw, dict):
            raise MissionFileError(path, where, "must be an object")
        if raw.get("type") == "ComplexItem":
            group = len(complex_items)
            complex_items.append(_complex(path, where, raw))
            kind = complex_items[-1].kind
            for k, sub in enumerate(raw["TransectStyleComplexItem"]["Items"]):
                sub_where = f"{where}.TransectStyleComplexItem.Items[{k}]"
                item, mode, alt, _ = simple(path, sub_where, sub)
                label = f"{where} ({kind}) item {k}"
                entries.append(Entry(item, label, json.dumps(sub), mode, alt, group))
            continue
        item, mode, alt, jump_id = simple(path, where, raw)
        if jump_id is not None:
            jump_ids.setdefault(jump_id, len(entries))
        entries.append(Entry(item, where, json.dumps(raw), mode, alt))
    for n, entry in enumerate(entries):
        if entry.item.command != Command.DO_JUMP:
            continue
        target = jump_ids.get(int(entry.item.param1)) if _whole(entry.item.param1) else None
        if target is None:
            raise MissionFileError(
                path,
                f"{entry.label}.params[0]",
                f"the DO_JUMP's target doJumpId {entry.item.param1:g} is no item of the mission",
                "set params[0] to the doJumpId of the item to jump to",
            )
        entries[n] = _with_param1(entry, float(target))
    if len(entries) > checks.MAX_ITEMS:
        raise MissionFileError(
            path,
            "mission.items",
            f"holds {len(entries)} items with those of its complex items, more than the "
            f"{checks.MAX_ITEMS} that MAVLink can count",
            "split the mission",
        )
    return PlanItems(tuple(entries), tuple(complex_items))


def simple(
    path: Path, where: str, raw: Any
) -> tuple[MissionItem, int | None, float | None, int | None]:
    """One ``SimpleItem`` in any of its forms: ``(item, AltitudeMode, Altitude, doJumpId)``.

    DO_JUMP's ``param1`` is returned as the file gives it (a ``doJumpId``).
    """
    if not isinstance(raw, dict):
        raise MissionFileError(path, where, "must be an object")
    kind = raw.get("type")
    if not isinstance(kind, str):
        if any(k in raw for k in ("Type", "Command", "Params", "Frame")):
            raise MissionFileError(
                path,
                where,
                "has capitalised keys (Type, Command, Params ...): QGroundControl reads only "
                "its own lower-case keys and does not load this file",
                "write the keys as QGroundControl does (type, command, frame, params, "
                "autoContinue), or save the mission from QGroundControl",
            )
        raise MissionFileError(
            path, f"{where}.type", 'missing; QGroundControl requires it ("SimpleItem")'
        )
    params = _params(path, where, raw)
    if kind == "missionItem" and "params" not in raw:
        kind = "SimpleItem"  # the first item format
    if kind != "SimpleItem":
        raise MissionFileError(
            path, f"{where}.type", f"expected SimpleItem, got {checks.printable(kind)}"
        )
    command = checks.integer(
        path, f"{where}.command", raw.get("command"), checks.COMMAND_RANGE, "MAV_CMD id"
    )
    frame = checks.integer(
        path, f"{where}.frame", raw.get("frame"), checks.FRAME_RANGE, "MAV_FRAME id"
    )
    auto = raw.get("autoContinue")
    if not isinstance(auto, bool):
        what = "missing; QGroundControl requires it" if auto is None else "expected"
        raise MissionFileError(path, f"{where}.autoContinue", f"{what} true or false")
    jump_id = raw.get("doJumpId")
    if jump_id is not None:
        jump_id = int(checks.number(path, f"{where}.doJumpId", jump_id))
    mode, alt, amsl = _altitude_keys(path, where, raw)
    p = [_param(path, f"{where}.params[{k}]", v) for k, v in enumerate(params)]
    if frame in ITEM_FRAME or frame in FILE_FRAME:
        x = y = 0
        if not (math.isnan(p[4]) or math.isnan(p[5]) or (p[4] == 0 and p[5] == 0)):
            lat, lon = checks.latlon(path, f"{where}.params", p[4], p[5])
            x, y = deg_e7(lat), deg_e7(lon)
        frame = ITEM_FRAME.get(frame, frame)
        if math.isnan(p[6]) and mode == CALC_ABOVE_TERRAIN and frame == Frame.GLOBAL_INT:
            p[6] = math.nan if amsl is None else amsl
        if not math.isnan(p[6]):
            checks.altitude(path, f"{where}.params[6]", p[6])
    elif frame == Frame.MISSION:
        # x/y are plain integers here, as MAVSDK reads them.
        x, y = (
            0 if math.isnan(v) else checks.integer(path, w, int(v), checks.INT32_RANGE, "int32")
            for v, w in ((p[4], f"{where}.params[4]"), (p[5], f"{where}.params[5]"))
        )
    else:
        raise MissionFileError(
            path, f"{where}.frame", f"frame {frame} is not supported (global or mission frames)"
        )
    # A position with no altitude (null, as QGC saves some generated survey items) is kept: it
    # is routed on its latitude and longitude, and refused only where it would be uploaded.
    item = MissionItem(command, frame, x, y, p[6], p[0], p[1], p[2], p[3], auto)
    return item, mode, alt, jump_id


def _params(path: Path, where: str, raw: dict[str, Any]) -> list[Any]:
    """The 7 raw parameter values of any item form (``coordinate`` appended as QGC does)."""
    if "params" in raw:
        params = raw["params"]
        if not isinstance(params, list):
            raise MissionFileError(path, f"{where}.params", "expected a list of 7 values")
        params = list(params)
    else:
        params = []
        for k in range(1, 5):
            key = f"param{k}"
            if key not in raw:
                raise MissionFileError(
                    path, f"{where}.params", "missing (expected 7 values, or param1..param4)"
                )
            value = raw[key]
            params.append(0.0 if value is None else value)  # QGC reads a null one as 0
    if "coordinate" in raw:
        coordinate = raw["coordinate"]
        if not isinstance(coordinate, list) or len(coordinate) != 3:
            raise MissionFileError(path, f"{where}.coordinate", "expected [lat, lon, altitude]")
        if len(params) != 4:
            raise MissionFileError(
                path,
                f"{where}.params",
                f"holds {len(params)} values beside a coordinate; QGroundControl takes 4 "
                "params with a coordinate, 7 without, and does not load this item",
                "drop the coordinate or keep 4 params",
            )
        params += coordinate
    if len(params) != 7:
        raise MissionFileError(path, f"{where}.params", "expected a list of 7 values")
    return params


def _altitude_keys(
    path: Path, where: str, raw: dict[str, Any]
) -> tuple[int | None, float | None, float | None]:
    """``AltitudeMode``, ``Altitude`` and ``AMSLAltAboveTerrain`` (``None`` where absent/null)."""
    mode = raw.get("AltitudeMode")
    if mode is not None:
        mode = int(checks.number(path, f"{where}.AltitudeMode", mode, 0, 5))  # QGC's toInt()
    values: list[float | None] = []
    for key in ("Altitude", "AMSLAltAboveTerrain"):
        value = raw.get(key)
        values.append(None if value is None else checks.altitude(path, f"{where}.{key}", value))
    return mode, values[0], values[1]


def _param(path: Path, where: str, value: Any) -> float:
    """A parameter: ``null`` and NaN mean "unset" (NaN); infinities are errors."""
    if value is None:
        return math.nan
    if isinstance(value, float) and math.isnan(value):
        return math.nan
    return checks.float32(path, where, checks.number(path, where, value))


def _complex(path: Path, where: str, raw: dict[str, Any]) -> ComplexItem:
    """A complex item whose items the file holds; refuses the others with a line naming them."""
    kind = raw.get("complexItemType")
    if not isinstance(kind, str):
        raise MissionFileError(path, f"{where}.complexItemType", "missing or not a string")
    shown = checks.printable(kind)
    if kind in _GENERATED:
        raise MissionFileError(
            path,
            where,
            f"{_GENERATED[kind]}: QGroundControl generates its items from its settings when it "
            "loads the plan, so the file holds none to read, and uav-planner does not generate "
            "them",
            "upload the plan from QGroundControl and download the mission back from the vehicle "
            "(its items are then simple items), or replace the pattern with waypoints",
        )
    if kind not in ("survey", "CorridorScan"):
        raise MissionFileError(
            path,
            f"{where}.complexItemType",
            f"unknown complex item {shown}; QGroundControl loads survey, CorridorScan, "
            "StructureScan, fwLandingPattern and vtolLandingPattern",
        )
    version = raw.get("version")
    if kind == "survey":
        if not isinstance(version, int) or version not in _SURVEY_VERSIONS:
            raise MissionFileError(
                path,
                f"{where}.version",
                f"survey version {checks.shown(version)}: QGroundControl loads versions 2 to 5",
            )
        if version < 4:
            raise MissionFileError(
                path,
                where,
                f"a survey of version {version} holds no items: QGroundControl generates them "
                "when it loads the plan",
                _RESAVE + " (it then saves the survey's items)",
            )
    transect = raw.get("TransectStyleComplexItem")
    items = transect.get("Items") if isinstance(transect, dict) else None
    if not isinstance(items, list) or not items:
        raise MissionFileError(
            path,
            f"{where}.TransectStyleComplexItem.Items",
            f"missing or empty: the {shown} holds none of the items QGroundControl generated "
            "for it",
            _RESAVE + " (it then saves them)",
        )
    return ComplexItem(kind, where, json.dumps(raw))


def _whole(value: float) -> bool:
    return value == value and abs(value) < 2**31 and value == int(value)


def _with_param1(entry: Entry, value: float) -> Entry:
    return replace(entry, item=replace(entry.item, param1=value))


# --- writing -------------------------------------------------------------------------------------


def load_json(text: str) -> Any:
    """Parse JSON this package stored (``raw``, ``doc``), a NaN read as ``null`` (QGC's NaN)."""
    return json.loads(text, parse_constant=lambda _: None)


def json_number(value: float) -> float | None:
    """A float for JSON: NaN is ``null``."""
    return None if math.isnan(value) else value


def simple_item(
    index: int,
    item: MissionItem,
    altitude_mode: int | None = None,
    altitude: float | None = None,
) -> dict[str, Any]:
    """One ``SimpleItem``; ``doJumpId`` is ``index + 1`` (QGC's sequence number).

    Items in the file frames (0, 3, 10), as ArduPilot reads them back, are written as they are.
    ``altitude_mode``/``altitude`` (an entry's) replace the mode the frame implies; with mode 3
    ("calculated above terrain") ``params[6]`` is null, ``Altitude`` the height above terrain and
    ``AMSLAltAboveTerrain`` the item's ``z`` (null when unset), as QGroundControl saves it.
    """
    positioned = item.frame in FILE_FRAME or item.frame in ITEM_FRAME
    frame = FILE_FRAME.get(item.frame, item.frame)
    scale = 1e7 if positioned else 1.0
    params = [item.param1, item.param2, item.param3, item.param4]
    terrain_calc = altitude_mode == CALC_ABOVE_TERRAIN
    z = None if terrain_calc else json_number(item.z)
    out: dict[str, Any] = {
        "type": "SimpleItem",
        "command": item.command,
        "frame": frame,
        "params": [json_number(v) for v in params] + [item.x / scale, item.y / scale, z],
        "autoContinue": item.autocontinue,
        "doJumpId": index + 1,
    }
    if altitude_mode is not None:
        out["AltitudeMode"] = altitude_mode
        out["Altitude"] = altitude if altitude is not None else json_number(item.z)
        out["AMSLAltAboveTerrain"] = json_number(item.z) if terrain_calc else None
    elif positioned and frame in ALTITUDE_MODE:
        out["AltitudeMode"] = ALTITUDE_MODE[frame]
        out["Altitude"] = json_number(item.z)
        # Only QGC's "calculated above terrain" mode uses this; QGC itself writes null otherwise.
        out["AMSLAltAboveTerrain"] = None
    return out


def survey_complex_item(
    polygon: Sequence[tuple[float, float]],
    camera: CameraCalc,
    options: SurveyOptions,
    items: Sequence[MissionItem],
    *,
    shots: int,
    sensor: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """A QGroundControl survey complex item (version 5) of a survey planned here.

    Its ``CameraCalc`` reads back (:meth:`~uav_planner.planning.camera.CameraCalc.from_qgc`) as
    ``camera``, and its options as ``options``; ``Items`` are ``items``, ``CameraShots`` is
    ``shots``.

    Parameters
    ----------
    polygon
        The survey area, ``(lat, lon)`` degrees, not closed.
    camera, options
        The camera and the options, ``options.angle_deg`` the angle flown (not ``None``).
    items
        The survey's items.
    shots
        Its photo count, as QGroundControl counts them.
    sensor
        For a camera given by its sensor: QGC's ``SensorWidth``, ``SensorHeight``,
        ``ImageWidth``, ``ImageHeight``, ``FocalLength``, ``SideOverlap``, ``FrontalOverlap``,
        ``Landscape`` and ``ValueSetIsDistance``; ``None`` for a manual camera.
    """
    from ..planning.camera import MANUAL_CAMERA

    calc: dict[str, Any] = {
        "version": 2,
        "CameraName": camera.name if sensor is not None else MANUAL_CAMERA,
        "DistanceToSurface": camera.distance_to_surface_m,
        "DistanceMode": 1 if camera.relative else 2,
        "AdjustedFootprintSide": camera.spacing_m,
        "AdjustedFootprintFrontal": camera.trigger_distance_m,
        "FixedOrientation": False,
        "MinTriggerInterval": 0,
    }
    if sensor is not None:
        calc |= dict(sensor)
        calc["ImageDensity"] = camera.gsd_cm_px
    return {
        "type": "ComplexItem",
        "complexItemType": "survey",
        "version": 5,
        "angle": options.angle_deg,
        "entryLocation": 0,
        "flyAlternateTransects": options.fly_alternate,
        "splitConcavePolygons": False,
        "polygon": [[lat, lon] for lat, lon in polygon],
        "TransectStyleComplexItem": {
            "version": 2,
            "CameraCalc": calc,
            "CameraShots": shots,
            "CameraTriggerInTurnAround": options.trigger_in_turnaround,
            "HoverAndCapture": options.hover_and_capture,
            "Refly90Degrees": options.refly_90,
            "TurnAroundDistance": options.turnaround_m,
            "Items": [simple_item(k, it) for k, it in enumerate(items)],
            "VisualTransectPoints": [],
        },
    }


def same_item(a: MissionItem, b: MissionItem) -> bool:
    """Whether two items are equal, NaN equal to NaN (dataclass ``==`` says NaN != NaN)."""
    for f in fields(MissionItem):
        u, v = getattr(a, f.name), getattr(b, f.name)
        if u != v and not (isinstance(u, float) and isinstance(v, float) and u != u and v != v):
            return False
    return True


def write_items(
    entries: tuple[Entry, ...], complex_items: tuple[ComplexItem, ...]
) -> tuple[list[dict[str, Any]], list[str], list[dict[str, Any]]]:
    """The ``mission.items`` of ``entries``, notes, and the records of the replanned surveys.

    A complex item whose entries are all there, unchanged, in their order and with nothing
    inserted among them is written back as its own JSON. Otherwise its entries are written as
    simple items (a note says which and why). A kept simple item is written from its ``raw``
    JSON with only ``doJumpId`` (renumbered 1..N, QGC's sequence) and a DO_JUMP's target
    rewritten; any other entry is formatted by :func:`simple_item`.

    Returns
    -------
    items, notes, replanned
        The items; one note per complex item written as its simple items; and, for each complex
        item whose items were planned anew here (or read back so, and unchanged) and lie
        together with nothing among them, its ``uavPlanner.surveys`` record (module text).
    """
    kept, notes = _kept_groups(entries, complex_items)
    out: list[dict[str, Any]] = []
    written: set[int] = set()
    at: list[int] = []  # entry -> index of its item in ``out``
    for n, entry in enumerate(entries):
        at.append(len(out))
        group = entry.group
        if group is not None and group in kept:
            if group not in written:
                written.add(group)
                out.append(load_json(complex_items[group].raw))
            continue
        out.append(_entry_item(n, entry, len(entries)))
    return out, notes, _replanned_records(entries, complex_items, at)


def items_check(items: Sequence[MissionItem]) -> str:
    """A short digest of what the items fly: command, latitude, longitude and altitude of each.

    Written with a replanned survey's record, and compared on reading: a file whose items were
    edited since (moved, added, removed) no longer matches it.
    """
    rows = [[it.command, it.x, it.y, None if math.isnan(it.z) else round(it.z, 3)] for it in items]
    return hashlib.sha256(json.dumps(rows).encode()).hexdigest()[:16]


def _group_spans(entries: tuple[Entry, ...]) -> dict[int, list[int]]:
    """Each complex item's entry indices, in order."""
    at: dict[int, list[int]] = {}
    for n, entry in enumerate(entries):
        if entry.group is not None:
            at.setdefault(entry.group, []).append(n)
    return at


def _together(where: list[int]) -> bool:
    return where == list(range(where[0], where[0] + len(where)))


def _replanned_records(
    entries: tuple[Entry, ...], complex_items: tuple[ComplexItem, ...], at: list[int]
) -> list[dict[str, Any]]:
    """The ``uavPlanner.surveys`` records of the replanned complex items (module text)."""
    records = []
    for group, where in sorted(_group_spans(entries).items()):
        complex_item = complex_items[group]
        planned = all(entries[n].raw is None for n in where)
        if not (planned or complex_item.replanned) or not _together(where):
            continue
        records.append(
            {
                "first": at[where[0]],
                "count": len(where),
                "check": items_check([entries[n].item for n in where]),
                "complexItem": load_json(complex_item.raw),
            }
        )
    return records


def restore_replanned(
    path: Path, where: str, raws: list[Any], items: PlanItems, records: Any
) -> tuple[PlanItems, list[str]]:
    """``items`` with the simple items of each replanned-survey record grouped under it again.

    Parameters
    ----------
    path
        The file, for the notes.
    where
        Where the file holds ``records`` (``"uavPlanner.surveys"``).
    raws
        The file's ``mission.items``, as :func:`read_items` read them into ``items``.
    items
        What :func:`read_items` read.
    records
        The key's value (module text); ``None`` when the file has none.

    Returns
    -------
    items, notes
        The items, the restored complex items appended (flagged
        :attr:`~uav_planner.mission.ComplexItem.replanned`); a note for each record left unused
        (the items were edited since, or the record is malformed): its items stay plain items.
    """
    if records is None:
        return items, []
    if not isinstance(records, list):
        return items, [f"{where} is not a list: ignored, the items read as plain items"]
    first_entry: list[int] = []  # mission.items[i] -> index of its (first) entry
    count = 0
    for raw in raws:
        first_entry.append(count)
        complex_raw = raw.get("type") == "ComplexItem"
        count += len(raw["TransectStyleComplexItem"]["Items"]) if complex_raw else 1
    entries = list(items.entries)
    complex_items = list(items.complex_items)
    notes: list[str] = []
    for k, record in enumerate(records):
        rwhere = f"{where}[{k}]"
        span = _record_span(record, raws)
        if span is None:
            notes.append(f"{rwhere} names no run of simple items: ignored")
            continue
        first, n = span
        lo = first_entry[first]
        shown = f"mission.items[{first}..{first + n - 1}]"
        run = entries[lo : lo + n]
        if (
            any(e.group is not None for e in run)
            or items_check([e.item for e in run]) != record["check"]
        ):
            notes.append(
                f"{shown} are no longer the {n} items uav-planner planned for the survey of "
                f"{rwhere} (edited since it was written): they are read as plain items"
            )
            continue
        try:
            survey = _complex(path, f"{rwhere}.complexItem", record["complexItem"])
        except MissionFileError as e:
            notes.append(f"{e.where}: {e.what}: ignored, {shown} are read as plain items")
            continue
        group = len(complex_items)
        complex_items.append(replace(survey, label=shown, replanned=True))
        entries[lo : lo + n] = [replace(e, group=group) for e in run]
    return PlanItems(tuple(entries), tuple(complex_items)), notes


def _record_span(record: Any, raws: list[Any]) -> tuple[int, int] | None:
    """A well-formed record's ``(first, count)`` over simple items of ``raws``; else ``None``."""
    if not isinstance(record, dict) or not isinstance(record.get("check"), str):
        return None
    if not isinstance(record.get("complexItem"), dict):
        return None
    first, count = record.get("first"), record.get("count")
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in (first, count)):
        return None
    assert isinstance(first, int) and isinstance(count, int)
    if first < 0 or count < 1 or first + count > len(raws):
        return None
    if any(raws[i].get("type") == "ComplexItem" for i in range(first, first + count)):
        return None
    return first, count


def _entry_item(n: int, entry: Entry, count: int) -> dict[str, Any]:
    """Entry ``n`` as a SimpleItem: its ``raw`` where that still holds the item, else formatted.

    A DO_JUMP's ``param1`` becomes its target's ``doJumpId`` (the target's index + 1).
    """
    item = entry.item
    if item.command == Command.DO_JUMP:
        if not (_whole(item.param1) and 0 <= item.param1 < count):
            raise ValueError(f"entry {n} ({entry.label or 'new'}): its DO_JUMP target is no entry")
        item = replace(item, param1=item.param1 + 1)
    if entry.raw is not None:
        doc = load_json(entry.raw)
        if _holds(doc, item):
            doc["doJumpId"] = n + 1
            if item.command == Command.DO_JUMP:
                _set_param1(doc, item.param1)
            return doc
    return simple_item(n, item, entry.altitude_mode, entry.altitude)


def _holds(doc: Any, item: MissionItem) -> bool:
    """Whether a raw item reads as ``item`` (a DO_JUMP's target aside: it is renumbered)."""
    try:
        again = simple(Path("<entry>"), "item", doc)[0]
    except MissionFileError:
        return False
    if item.command == Command.DO_JUMP:
        again = replace(again, param1=item.param1)
    return same_item(again, item)


def _set_param1(doc: dict[str, Any], value: float) -> None:
    if "params" in doc:
        doc["params"][0] = value
    else:
        doc["param1"] = value


def _kept_groups(
    entries: tuple[Entry, ...], complex_items: tuple[ComplexItem, ...]
) -> tuple[set[int], list[str]]:
    """The complex items written back whole, and a note for each of the others."""
    at = _group_spans(entries)
    targets = {
        int(e.item.param1)
        for e in entries
        if e.item.command == Command.DO_JUMP and _whole(e.item.param1)
    }
    kept: set[int] = set()
    notes: list[str] = []
    for group, where in sorted(at.items()):
        complex_item = complex_items[group]
        saved = load_json(complex_item.raw)["TransectStyleComplexItem"]["Items"]
        reason = ""
        inserted = any(entries[n].raw is None for n in where)
        if all(entries[n].raw is None for n in where):
            reason = "it was planned anew around the zones"
        elif inserted or not _together(where):
            reason = "waypoints were inserted among its items"
        elif complex_item.replanned:
            continue  # read back as the simple items planned here, and written so again
        elif len(where) != len(saved):
            reason = "items of it were removed"
        elif any(targets.intersection(where)):
            reason = "a DO_JUMP lands on an item inside it"
        else:
            for n, sub in zip(where, saved, strict=True):
                entry = entries[n]
                if entry.raw is None:
                    reason = "waypoints were inserted among its items"
                    break
                if load_json(entry.raw) != sub or not _holds(sub, entry.item):
                    reason = "an item inside it was changed"
                    break
        if reason:
            notes.append(
                f"{complex_item.label} ({complex_item.kind}) was written as its {len(where)} "
                f"simple items, as {reason}"
            )
        else:
            kept.add(group)
    return kept, notes
