"""Field checks and limits shared by the mission readers.

Each failure is a MissionFileError naming the file, the field and the fix. The limits below bound
what a file may ask for, so that every file is read in bounded time and memory and every value it
holds can be packed into a MAVLink message (the README's "Mission files" section lists them).
"""

from __future__ import annotations

import json
import math
import os
import stat
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import MissionFileError
from ..geometry.frames import MAX_DISTANCE_M, LocalFrame
from ..geometry.zones import ring_problems
from ..mission import Mission

MAX_FILE_BYTES = 64 * 2**20
"""Largest mission file read, bytes (64 MiB); only regular files are read."""

MAX_JSON_DEPTH = 32
"""Deepest nesting of JSON arrays and objects (a GeoJSON MultiPolygon needs 8)."""

MAX_ZONES = 5_000
"""Most fence polygons, circles and no-fly zones (holes included) in one file."""

MAX_VERTICES = 100_000
"""Most polygon vertices in one file, all polygons together."""

MAX_ITEMS = 65_535
"""Most mission items, and most fence items or rally points, in one file (MAVLink counts are
16-bit)."""

MAX_ALTITUDE_M = 10_000.0
"""Largest flight altitude, metres (``--altitude``, a file's ``altitude_m``)."""

MAX_ITEM_ALTITUDE_M = 100_000.0
"""Largest altitude magnitude a file's items, home and rally points may give, metres. Wider than
any flight: real files hold odd values where the vehicle ignores them (ArduPilot's rover tests
give 11 km "relative" heights), and Mission Planner loads them."""

MAX_NAME_CHARS = 256
"""Longest mission name or category, characters."""

FLOAT32_MAX = 3.4028234663852886e38
"""Largest finite float32: the bound of every MAVLink float field (item parameters, z)."""

INT32_RANGE = range(-(2**31), 2**31)
"""MAVLink int32 fields: an item's x and y."""

COMMAND_RANGE = range(2**16)
"""MAV_CMD ids (uint16)."""

FRAME_RANGE = range(2**8)
"""MAV_FRAME ids (uint8)."""

_INT_DIGITS = 18
"""Longer JSON integers are read as floats: Python's ``int`` refuses over 4300 digits and its
``float`` overflows at 309, so such a number meets the range checks as a float."""


def printable(text: str, limit: int = 40) -> str:
    r"""Escape what a terminal would act on and cut a text short, for messages.

    Parameters
    ----------
    text
        Text from a file.
    limit
        Most characters kept (an ellipsis marks a cut).

    Returns
    -------
    str
        ``text`` with control characters, format characters (bidirectional overrides), line
        separators and lone surrogates written as Python escapes (``\\n``, ``\\x1b``,
        ``\\ud800``), so that it prints as one line and encodes to UTF-8.
    """
    out = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text[: limit + 1])
    return out if len(out) <= limit else out[: limit - 1] + "…"


MAX_PATH_CHARS = 4096
"""Longest file name a message shows whole (Linux's PATH_MAX)."""


def file_name(path: str | Path) -> str:
    """A file name as messages print it: escaped as :func:`printable` does, on one line."""
    return printable(str(path), MAX_PATH_CHARS)


def shown(value: Any, limit: int = 40) -> str:
    """A JSON value as a message shows it: JSON text (escaped, one line), cut short."""
    return printable(json.dumps(value, ensure_ascii=True, allow_nan=True), limit)


def name(path: Path, where: str, value: Any) -> str:
    """A short text (a mission's name or category), with unprintable characters escaped."""
    if not isinstance(value, str):
        raise MissionFileError(path, where, f"expected a string, got {shown(value)}")
    if len(value) > MAX_NAME_CHARS:
        raise MissionFileError(
            path, where, f"is {len(value)} characters long, at most {MAX_NAME_CHARS}"
        )
    return printable(value, 4 * MAX_NAME_CHARS)


def read_bytes(path: Path, limit: int = MAX_FILE_BYTES, kind: str = "mission file") -> bytes:
    """A regular file's content, at most ``limit`` bytes (a ``kind``, for the messages).

    Devices (``/dev/zero``), pipes and sockets are refused before anything is read: opening
    without blocking and checking the opened file means a FIFO cannot stall the reader.
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise MissionFileError(path, "", "no such file", "check the path") from None
    except OSError as e:
        raise MissionFileError(path, "", f"cannot be read ({e.strerror})") from None
    size = f"{limit // 2**20} MiB" if limit % 2**20 == 0 else f"{limit} bytes"
    too_large = MissionFileError(
        path,
        "",
        f"is larger than {size}, the limit for a {kind}",
        "split the mission or simplify its polygons" if limit == MAX_FILE_BYTES else "",
    )
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode) or info.st_size > limit:
        os.close(fd)
        if stat.S_ISDIR(info.st_mode):
            raise MissionFileError(path, "", "is a directory", f"give a {kind}")
        if not stat.S_ISREG(info.st_mode):
            raise MissionFileError(
                path, "", "not a regular file (a device, pipe or socket)", f"give a {kind}"
            )
        raise too_large
    with os.fdopen(fd, "rb") as f:
        try:
            data = f.read(limit + 1)  # one byte more shows a file that grew
        except OSError as e:
            raise MissionFileError(path, "", f"cannot be read ({e.strerror})") from None
    if len(data) > limit:
        raise too_large
    return data


def utf8_text(data: bytes, errors: str = "strict") -> str:
    """UTF-8 bytes as text, without a leading byte-order mark.

    Editors on Windows start UTF-8 files with a BOM (``EF BB BF``); RFC 8259 §8.1 lets a JSON
    parser ignore it, and every text file the tool reads is read through here.

    Parameters
    ----------
    data
        The file's bytes.
    errors
        As for :meth:`bytes.decode`.

    Raises
    ------
    UnicodeDecodeError
        ``data`` is not UTF-8 (with ``errors="strict"``); its ``start`` counts the BOM's bytes.
    """
    return data.decode("utf-8", errors).removeprefix("\ufeff")


def read_text(path: Path) -> str:
    """Read a UTF-8 text file (a leading byte-order mark is dropped).

    A missing, unreadable, oversized or non-UTF-8 file is a MissionFileError. A NUL byte counts
    as not UTF-8 text: no mission file holds one, and UTF-16 or UTF-32 text without a BOM is
    valid UTF-8 where it is ASCII, NULs between the letters.
    """
    data = read_bytes(path)
    try:
        text = utf8_text(data)
    except UnicodeDecodeError as e:
        at = e.start
    else:
        if "\x00" not in text:
            return text
        at = data.index(b"\x00")
    raise MissionFileError(path, f"byte {at}", "not UTF-8 text", "save the file as UTF-8")


def _json_int(text: str) -> int | float:
    return int(text) if len(text) <= _INT_DIGITS else float(text)


def _depth(doc: Any) -> int:
    """How deep JSON arrays and objects nest in ``doc`` (without recursion)."""
    deepest = 0
    stack = [(doc, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > deepest:
            deepest = depth
            if deepest > MAX_JSON_DEPTH:
                break
        children = node.values() if isinstance(node, dict) else node
        stack.extend((c, depth + 1) for c in children if isinstance(c, dict | list))
    return deepest


def read_json(path: Path) -> Any:
    """Parse a JSON file.

    A missing, empty, malformed, oversized or too deeply nested file is a MissionFileError.
    """
    text = read_text(path)
    if not text.strip():
        raise MissionFileError(
            path, "", "the file is empty", "give a .plan, .geojson or local-map JSON file"
        )
    too_deep = MissionFileError(
        path, "", f"JSON nested deeper than {MAX_JSON_DEPTH} levels", "is it a mission file?"
    )
    try:
        doc = json.loads(text, parse_int=_json_int)
    except json.JSONDecodeError as e:
        raise MissionFileError(
            path, f"line {e.lineno} column {e.colno}", f"not valid JSON ({e.msg})"
        ) from None
    except RecursionError:
        raise too_deep from None
    if isinstance(doc, dict | list) and _depth(doc) > MAX_JSON_DEPTH:
        raise too_deep
    return doc


_SEQUENCES = (list, tuple)
_NUMBERS = (int, float)
"""The exact types :func:`pair` takes without a closer look (not bool, no subclass)."""


def number(
    path: Path, where: str, value: Any, low: float = -math.inf, high: float = math.inf
) -> float:
    """A finite number within ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MissionFileError(path, where, f"expected a number, got {shown(value)}")
    v = float(value)
    if not math.isfinite(v):
        raise MissionFileError(path, where, f"is {v}, not a finite number")
    if not low <= v <= high:
        raise MissionFileError(path, where, f"is {v:g}, out of the range [{low:g}, {high:g}]")
    return v


def non_negative(path: Path, where: str, value: Any, high: float = math.inf) -> float:
    """A finite number ≥ 0 and ≤ ``high``."""
    v = number(path, where, value)
    if v < 0:
        raise MissionFileError(path, where, f"is {v:g}, must be ≥ 0")
    if v > high:
        raise MissionFileError(path, where, f"is {v:g} m, at most {high:g} m")
    return v


def altitude(path: Path, where: str, value: Any) -> float:
    """An item's, home's or rally point's altitude in metres, within ±:data:`MAX_ITEM_ALTITUDE_M`."""
    return number(path, where, value, -MAX_ITEM_ALTITUDE_M, MAX_ITEM_ALTITUDE_M)


def clearance(path: Path, where: str, value: Any) -> float:
    """A clearance in metres, from 0 to :data:`MAX_DISTANCE_M`."""
    return non_negative(path, where, value, MAX_DISTANCE_M)


def flight_altitude(path: Path, where: str, value: Any) -> float:
    """A flight altitude above home in metres, from 0 to :data:`MAX_ALTITUDE_M`."""
    return non_negative(path, where, value, MAX_ALTITUDE_M)


def radius(path: Path, where: str, value: Any) -> float:
    """A circle's radius in metres, above 0 and at most :data:`MAX_DISTANCE_M`."""
    r = number(path, where, value)
    if r <= 0:
        raise MissionFileError(path, where, f"is {r:g}, must be > 0")
    if r > MAX_DISTANCE_M:
        raise MissionFileError(path, where, f"is {r:g} m, at most {MAX_DISTANCE_M:g} m")
    return r


def float32(path: Path, where: str, value: float) -> float:
    """A value for a MAVLink float field: NaN (unset) or finite within ±:data:`FLOAT32_MAX`."""
    if math.isnan(value):
        return value
    if not -FLOAT32_MAX <= value <= FLOAT32_MAX:
        raise MissionFileError(
            path,
            where,
            f"is {value:g}, beyond the ±{FLOAT32_MAX:.4g} of a MAVLink float",
        )
    return value


def integer(path: Path, where: str, value: Any, bounds: range, what: str) -> int:
    """An integer within ``bounds`` (a MAVLink field's range)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise MissionFileError(path, where, f"expected an integer {what}, got {shown(value)}")
    if value not in bounds:
        raise MissionFileError(
            path,
            where,
            f"is {value}, out of the range [{bounds.start}, {bounds.stop - 1}] of a {what}",
        )
    return value


def array(path: Path, where: str, value: Any, limit: int | None = None) -> list[Any]:
    """A JSON array, of at most ``limit`` entries."""
    if not isinstance(value, list):
        raise MissionFileError(path, where, f"expected a list, got {shown(value)}")
    if limit is not None and len(value) > limit:
        raise MissionFileError(path, where, f"has {len(value)} entries, at most {limit}")
    return value


def _plain_pair(value: Any, bound: float) -> tuple[float, float] | None:
    """:func:`pair`'s answer for two plain numbers in range, else ``None``.

    Plain: a list or tuple of a finite int or float (not bool, no subclass) each; otherwise
    :func:`pair` looks closer and names what is wrong.
    """
    if type(value) in _SEQUENCES and len(value) >= 2:
        a, b = value[0], value[1]
        if type(a) in _NUMBERS and type(b) in _NUMBERS:
            x, y = float(a), float(b)
            if -bound <= x <= bound and -bound <= y <= bound and math.isfinite(x + y):
                return x, y
    return None


def pairs(
    path: Path, where: str, values: list[Any], bound: float = math.inf
) -> list[tuple[float, float]]:
    """:func:`pair` of each of ``values`` (named ``where[i]``): a polygon's vertices.

    The name of a vertex is made only for one that is wrong: a city's 60 000 vertices took
    0.1 s of formatting.
    """
    out = []
    for i, v in enumerate(values):
        p = _plain_pair(v, bound)
        out.append(p if p is not None else pair(path, f"{where}[{i}]", v, bound))
    return out


def pair(path: Path, where: str, value: Any, bound: float = math.inf) -> tuple[float, float]:
    """Two finite numbers, each within ``±bound``."""
    plain = _plain_pair(value, bound)
    if plain is not None:
        return plain
    if not isinstance(value, list | tuple) or len(value) < 2:
        raise MissionFileError(path, where, f"expected a pair of numbers, got {shown(value)}")
    return (
        number(path, f"{where}[0]", value[0], -bound, bound),
        number(path, f"{where}[1]", value[1], -bound, bound),
    )


def latlon(path: Path, where: str, lat: Any, lon: Any) -> tuple[float, float]:
    """A latitude and longitude in degrees, in range."""
    la, lo = number(path, f"{where} latitude", lat), number(path, f"{where} longitude", lon)
    if not -90.0 <= la <= 90.0:
        raise MissionFileError(path, where, f"latitude {la:g} is out of range [-90, 90]")
    if not -180.0 <= lo <= 180.0:
        raise MissionFileError(path, where, f"longitude {lo:g} is out of range [-180, 180]")
    return la, lo


class Budget:
    """Counts of a file's zones and vertices as they are read, against the limits.

    :data:`MAX_ZONES` and :data:`MAX_VERTICES` refuse an oversized file before its polygons are
    built.

    Parameters
    ----------
    path
        The file (for error messages).
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.zones = 0
        self.vertices = 0

    def zone(self, where: str, vertices: int = 0) -> None:
        """Count one polygon of ``vertices`` vertices, or one circle."""
        self.zones += 1
        self.vertices += vertices
        if self.zones > MAX_ZONES:
            raise MissionFileError(
                self.path,
                where,
                f"more than {MAX_ZONES} fence polygons, circles and no-fly zones in all",
                "merge small zones or split the mission",
            )
        if self.vertices > MAX_VERTICES:
            raise MissionFileError(
                self.path,
                where,
                f"more than {MAX_VERTICES} polygon vertices in all",
                "simplify the polygons (e.g. with shapely's simplify)",
            )

    def ring(self, where: str, value: Any) -> list[Any]:
        """A polygon's list of vertices, counted as one zone."""
        vertices = array(self.path, where, value)
        self.zone(where, len(vertices))
        return vertices


def ring(path: Path, where: str, pts: list[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
    """A polygon ring: ≥ 3 distinct vertices, simple (no self-intersection), non-zero area.

    A repeated closing vertex is dropped.
    """
    return rings(path, [(where, pts)])[0]


def rings(
    path: Path, named: list[tuple[str, list[tuple[float, float]]]]
) -> list[tuple[tuple[float, float], ...]]:
    """:func:`ring` of each ``(where, vertices)``, checked all at once; the first bad one raises."""
    out = [tuple(pts[:-1] if len(pts) >= 2 and pts[0] == pts[-1] else pts) for _, pts in named]
    for (where, _), problem in zip(named, ring_problems(out), strict=True):
        if problem is not None:
            raise MissionFileError(path, where, *problem)
    return out


def span(path: Path, mission: Mission) -> None:
    """Raise unless the fence, the no-fly zones and the circles fit in a square of 1000 km.

    The side is :data:`MAX_DISTANCE_M`; this is checked before the workspace is built, as its cost
    grows with the area.
    """
    frame = LocalFrame(*mission.frame_origin)
    boxes: list[tuple[str, NDArray[np.float64]]] = []
    named = [
        (f"{k}[{i}]", r) for k in ("fence", "no_fly") for i, r in enumerate(getattr(mission, k))
    ]
    if named:
        # One conversion of every vertex: pymap3d costs about 0.1 ms a call, whatever its size.
        xy = frame.to_local(np.array([p for _, r in named for p in r], dtype=np.float64))
        ends = np.cumsum([0] + [len(r) for _, r in named[:-1]])
        low, high = np.minimum.reduceat(xy, ends), np.maximum.reduceat(xy, ends)
        boxes += [
            (w, np.concatenate([lo, hi])) for (w, _), lo, hi in zip(named, low, high, strict=True)
        ]
    for kind, circles in (
        ("fence_circles", mission.fence_circles),
        ("no_fly_circles", mission.no_fly_circles),
    ):
        for i, c in enumerate(circles):
            x, y = frame.point_to_local(c.center)
            r = c.radius_m
            boxes.append((f"{kind}[{i}]", np.array([x - r, y - r, x + r, y + r])))
    if not boxes:
        return
    b = np.array([box for _, box in boxes])
    size = float(max(b[:, 2].max() - b[:, 0].min(), b[:, 3].max() - b[:, 1].min()))
    if size <= MAX_DISTANCE_M:
        return
    own = np.maximum(b[:, 2] - b[:, 0], b[:, 3] - b[:, 1])
    k = int(own.argmax())
    where, what = boxes[k][0], f"spans {own[k] / 1000:.0f} km"
    if own[k] <= MAX_DISTANCE_M:
        where, what = "", f"the fence, no-fly zones and circles span {size / 1000:.0f} km"
    raise MissionFileError(
        path,
        where,
        f"{what}, more than the {MAX_DISTANCE_M / 1000:g} km limit",
        "check the coordinates (a latitude or longitude of 0?), or split the mission",
    )


def reach(path: Path, mission: Mission) -> None:
    """Raise unless the start, goal and rally points lie within 1000 km of the origin.

    The distance is :data:`MAX_DISTANCE_M`.
    """
    frame = LocalFrame(*mission.frame_origin)
    named = [("start", mission.home), ("goal", mission.goal)]
    named += [(f"rally[{i}]", (p[0], p[1])) for i, p in enumerate(mission.rally)]
    far = np.hypot(*frame.to_local(np.array([p for _, p in named], dtype=np.float64)).T)
    for (where, _), d in zip(named, far, strict=True):
        if not d <= MAX_DISTANCE_M:
            raise MissionFileError(
                path,
                where,
                f"lies {d / 1000:.0f} km from the origin, more than the "
                f"{MAX_DISTANCE_M / 1000:g} km limit",
                "check the coordinates",
            )
