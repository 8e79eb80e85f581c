"""QGroundControl's ``.mission`` files, the JSON it wrote before ``.plan`` (and still loads).

QGroundControl's ``MissionController::loadJsonFile`` takes two versions, told by ``version``:

- **1** (``"version": "1.0"``, no ``fileType``): ``MAV_AUTOPILOT``, ``plannedHomePosition`` as an
  item object, ``items`` of ``missionItem`` objects (``id``, ``coordinate``, ``param1`` …
  ``param4``) and ``complexItems`` (surveys of QGC's first survey item), all four required. Item
  ``id`` is its sequence number (home is 0) and a DO_JUMP's ``param1`` names one.
- **2** (``"fileType": "Mission"`` or none, ``"version": 2``): the ``mission`` section of a
  ``.plan`` as a file of its own (``firmwareType``, ``plannedHomePosition`` ``[lat, lon, alt]``,
  ``items`` of SimpleItems and ComplexItems).

Both are read through the ``.plan`` reader (:func:`~uav_planner.io.qgc_plan.parse_plan`), so
their items are read as QGC reads them; a whole mission read from one is written out as a
``.plan`` or a WPL file.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from ..errors import MissionFileError
from ..mission import Mission
from . import checks
from .qgc_plan import parse_plan

_V1_KEYS = ("plannedHomePosition", "items", "MAV_AUTOPILOT", "complexItems")


def is_qgc_mission(doc: Any) -> bool:
    """Whether a parsed JSON document is a QGroundControl ``.mission`` file (version 1 or 2)."""
    if not isinstance(doc, dict) or doc.get("fileType", "Mission") != "Mission":
        return False
    return "items" in doc and ("MAV_AUTOPILOT" in doc or "firmwareType" in doc)


def parse_qgc_mission(path: Path, doc: dict[str, Any]) -> Mission:
    """A ``.mission`` file as a whole mission (home, every item, firmware type).

    Raises
    ------
    MissionFileError
        A key QGroundControl requires is missing or malformed, or (version 1) the file holds
        complex items, which only QGroundControl can turn into items.
    """
    version = doc.get("version")
    if version in ("1.0", 1, 1.0):
        plan = _version1(path, doc)
    elif version == 2:
        plan = {k: v for k, v in doc.items() if k not in ("fileType", "groundStation")}
    else:
        raise MissionFileError(
            path,
            "version",
            f"is {checks.shown(version)}: QGroundControl loads .mission files of version 1 or 2",
        )
    wrapped = {"fileType": "Plan", "version": 1, "mission": plan}
    mission = parse_plan(path, wrapped)
    entries = tuple(
        replace(e, raw=None, label=e.label.replace("mission.items", "items", 1))
        for e in mission.entries
    )
    info = replace(mission.info, format="mission", doc=None)
    return replace(mission, entries=entries, info=info)


def _version1(path: Path, doc: dict[str, Any]) -> dict[str, Any]:
    """A version 1 file as the ``mission`` section of a ``.plan`` (items as QGC reads them)."""
    for key in _V1_KEYS:
        if key not in doc:
            raise MissionFileError(
                path, key, "missing; QGroundControl requires it in a version 1 .mission file"
            )
    if doc["complexItems"]:
        raise MissionFileError(
            path,
            "complexItems",
            "holds surveys of QGroundControl's first survey item, whose waypoints the file does "
            "not hold",
            "open the file in QGroundControl and save it as a .plan",
        )
    home = doc["plannedHomePosition"]
    coordinate = home.get("coordinate") if isinstance(home, dict) else None
    if not isinstance(coordinate, list) or len(coordinate) < 2:
        raise MissionFileError(
            path, "plannedHomePosition.coordinate", "expected [lat, lon, altitude AMSL]"
        )
    items = checks.array(path, "items", doc["items"], checks.MAX_ITEMS)
    # A version 1 item's id is its sequence number, which a DO_JUMP names: the .plan reader
    # finds jump targets by doJumpId.
    converted = [
        {**item, "doJumpId": item["id"]} if isinstance(item, dict) and "id" in item else item
        for item in items
    ]
    return {
        "version": 2,
        "firmwareType": doc["MAV_AUTOPILOT"],
        "plannedHomePosition": coordinate,
        "items": converted,
    }
