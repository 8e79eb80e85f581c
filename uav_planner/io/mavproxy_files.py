"""MAVProxy's and ArduPilot's plain-text fence and rally files.

- A *point-list fence* (MAVProxy ``fence load``, ArduPilot's autotest ``*-fence.txt``): one
  ``lat lon`` pair (degrees) per line; the first is the return point, the others the vertices of
  one inclusion polygon, the last usually repeating the first vertex to close it.
- A *rally list* (MAVProxy ``rally load``): one ``RALLY lat lon alt break_alt land_dir flags``
  line per point, the altitude in metres above home.

Both may hold blank lines and ``#`` comment lines. They are read into the mission items
pymavlink's ``MissionItemProtocol_Fence`` and ``_Rally`` make of them: a FENCE_RETURN_POINT and
POLYGON_VERTEX_INCLUSION items (``param1`` the vertex count) in frame GLOBAL; RALLY_POINT items in
frame GLOBAL_RELATIVE_ALT. A rally point's ``break_alt``, ``land_dir`` and ``flags`` have no
place in a RALLY_POINT item (pymavlink drops them too); they are checked to be numbers.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..errors import MissionFileError
from ..mission import MissionItem, deg_e7
from ..vocabulary import Command, Frame, MissionType
from . import checks

_POINT = re.compile(r"[-+]?[0-9.]+\s+[-+]?[0-9.]+")
"""The start of a point-list fence's first line (as pymavlink tells the format)."""


def _lines(text: str) -> list[tuple[int, list[str]]]:
    """``(line number, fields)`` of each line that is neither blank nor a ``#`` comment."""
    return [
        (n, line.split())
        for n, line in enumerate(text.splitlines(), start=1)
        if line.strip() and not line.lstrip().startswith("#")
    ]


def is_point_fence(text: str) -> bool:
    """Whether a file's text is a point-list fence (its first line two numbers)."""
    rows = _lines(text)
    return bool(rows) and _POINT.fullmatch(" ".join(rows[0][1])) is not None


def is_rally_list(text: str) -> bool:
    """Whether a file's text is a MAVProxy rally list (its first line starts ``RALLY``)."""
    rows = _lines(text)
    return bool(rows) and rows[0][1][0].upper() == "RALLY"


def _numbers(path: Path, n: int, fields: list[str], what: str) -> list[float]:
    try:
        return [float(f) for f in fields]
    except ValueError:
        raise MissionFileError(path, f"line {n}", f"{what} must be numbers") from None


def read_point_fence(path: str | Path) -> list[MissionItem]:
    """Read a point-list fence file.

    Parameters
    ----------
    path
        The file.

    Returns
    -------
    list of MissionItem
        A FENCE_RETURN_POINT (5000) at the first point, then one POLYGON_VERTEX_INCLUSION (5001)
        per vertex (``param1`` = the vertex count; a last point repeating the first vertex is
        dropped), frame GLOBAL, altitude 0, mission type FENCE.

    Raises
    ------
    MissionFileError
        A line is not two numbers, a point is no latitude and longitude, or fewer than three
        vertices follow the return point.
    """
    path = Path(path)
    points = []
    for n, fields in _lines(checks.read_text(path)):
        if len(fields) != 2:
            raise MissionFileError(
                path, f"line {n}", f"expected 'lat lon', got {len(fields)} fields"
            )
        lat, lon = _numbers(path, n, fields, "lat and lon")
        points.append(checks.latlon(path, f"line {n}", lat, lon))
    vertices = points[1:]
    if len(vertices) > 1 and vertices[-1] == vertices[0]:
        vertices.pop()
    if len(vertices) < 3:
        raise MissionFileError(
            path,
            "",
            f"has {len(vertices)} fence vertices after the return point; a polygon needs 3",
            "the first line is the return point, then one 'lat lon' line per vertex",
        )

    def item(command: int, lat: float, lon: float, count: int) -> MissionItem:
        return MissionItem(
            command,
            Frame.GLOBAL,
            deg_e7(lat),
            deg_e7(lon),
            0.0,
            param1=float(count),
            autocontinue=False,
            mission_type=MissionType.FENCE,
        )

    ret = item(Command.NAV_FENCE_RETURN_POINT, *points[0], 0)
    inclusion = Command.NAV_FENCE_POLYGON_VERTEX_INCLUSION
    return [ret, *(item(inclusion, lat, lon, len(vertices)) for lat, lon in vertices)]


def read_rally_list(path: str | Path) -> list[MissionItem]:
    """Read a MAVProxy rally file.

    Parameters
    ----------
    path
        The file.

    Returns
    -------
    list of MissionItem
        One RALLY_POINT (5100) per line, frame GLOBAL_RELATIVE_ALT, ``z`` the altitude above
        home in metres, mission type RALLY.

    Raises
    ------
    MissionFileError
        A line is not ``RALLY`` and six numbers, a point is no latitude and longitude, or an
        altitude is beyond ±10 km.
    """
    path = Path(path)
    items = []
    for n, fields in _lines(checks.read_text(path)):
        where = f"line {n}"
        if len(fields) != 7 or fields[0].upper() != "RALLY":
            raise MissionFileError(
                path, where, "expected 'RALLY lat lon alt break_alt land_dir flags'"
            )
        lat, lon, alt, _break_alt, _land_dir, _flags = _numbers(path, n, fields[1:], "values")
        lat, lon = checks.latlon(path, where, lat, lon)
        items.append(
            MissionItem(
                Command.NAV_RALLY_POINT,
                Frame.GLOBAL_RELATIVE_ALT,
                deg_e7(lat),
                deg_e7(lon),
                checks.altitude(path, f"{where} alt", alt),
                autocontinue=False,
                mission_type=MissionType.RALLY,
            )
        )
    if len(items) > checks.MAX_ITEMS:
        raise MissionFileError(
            path, "", f"has {len(items)} rally points, more than the {checks.MAX_ITEMS} of MAVLink"
        )
    return items
