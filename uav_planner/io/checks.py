"""Field checks shared by the mission readers.

Each failure is a MissionFileError naming the file, the field and the fix.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from shapely.geometry import MultiPoint, Polygon
from shapely.validation import explain_validity

from ..errors import MissionFileError


def read_text(path: Path) -> str:
    """A UTF-8 text file's content; a missing or unreadable file is a MissionFileError."""
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MissionFileError(path, "", "no such file", "check the path") from None
    except (OSError, UnicodeDecodeError) as e:
        raise MissionFileError(path, "", f"cannot be read ({e})") from None


def read_json(path: Path) -> Any:
    """Parse a JSON file; a missing, empty or malformed file is a MissionFileError."""
    text = read_text(path)
    if not text.strip():
        raise MissionFileError(
            path, "", "the file is empty", "give a .plan, .geojson or local-map JSON file"
        )
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise MissionFileError(
            path, f"line {e.lineno} column {e.colno}", f"not valid JSON ({e.msg})"
        ) from None


def number(path: Path, where: str, value: Any) -> float:
    """A finite number."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MissionFileError(path, where, f"expected a number, got {json.dumps(value)[:40]}")
    if not math.isfinite(value):
        raise MissionFileError(path, where, f"is {value}, not a finite number")
    return float(value)


def non_negative(path: Path, where: str, value: Any) -> float:
    """A finite number ≥ 0."""
    v = number(path, where, value)
    if v < 0:
        raise MissionFileError(path, where, f"is {v:g}, must be ≥ 0")
    return v


def array(path: Path, where: str, value: Any) -> list[Any]:
    """A JSON array."""
    if not isinstance(value, list):
        raise MissionFileError(path, where, f"expected a list, got {json.dumps(value)[:40]}")
    return value


def pair(path: Path, where: str, value: Any) -> tuple[float, float]:
    """Two finite numbers."""
    if not isinstance(value, list | tuple) or len(value) < 2:
        raise MissionFileError(
            path, where, f"expected a pair of numbers, got {json.dumps(value)[:40]}"
        )
    return number(path, f"{where}[0]", value[0]), number(path, f"{where}[1]", value[1])


def latlon(path: Path, where: str, lat: Any, lon: Any) -> tuple[float, float]:
    """A latitude and longitude in degrees, in range."""
    la, lo = number(path, f"{where} latitude", lat), number(path, f"{where} longitude", lon)
    if not -90.0 <= la <= 90.0:
        raise MissionFileError(path, where, f"latitude {la:g} is out of range [-90, 90]")
    if not -180.0 <= lo <= 180.0:
        raise MissionFileError(path, where, f"longitude {lo:g} is out of range [-180, 180]")
    return la, lo


def ring(path: Path, where: str, pts: list[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
    """A polygon ring: ≥ 3 distinct vertices, simple (no self-intersection), non-zero area.

    A repeated closing vertex is dropped.
    """
    if len(pts) >= 2 and pts[0] == pts[-1]:
        pts = pts[:-1]
    if len(set(pts)) < 3:
        raise MissionFileError(
            path, where, f"polygon has {len(set(pts))} distinct vertices, needs at least 3"
        )
    # Collinear within rounding (not only exactly): a sliver narrower than 1e-9 of the
    # polygon's size has no usable area. The hull, unlike the signed area, is not fooled by a
    # symmetric bow-tie.
    xmin, ymin, xmax, ymax = MultiPoint(pts).bounds
    if MultiPoint(pts).convex_hull.area <= 1e-9 * ((xmax - xmin) ** 2 + (ymax - ymin) ** 2):
        raise MissionFileError(path, where, "polygon has zero area (its vertices are collinear)")
    poly = Polygon(pts)
    if not poly.is_valid:
        raise MissionFileError(
            path,
            where,
            f"polygon is not simple: {explain_validity(poly)}",
            "reorder the vertices so that its edges do not cross",
        )
    return tuple(pts)
