"""``--no-fly FILE``: the zones of a fence or zone file, whatever tool wrote it.

The format is told by the content, not the file name:

- a QGroundControl ``.plan`` (JSON, ``"fileType": "Plan"``): its ``geoFence``;
- a GeoJSON FeatureCollection: its ``"fence"`` and ``"no-fly"`` polygons and circles, as
  :mod:`uav_planner.io.geojson` reads them;
- a QGC WPL 110 fence file (Mission Planner, MAVProxy ``fence save``): items 5001–5004, with
  5005 (a circle around home) and 5000 (the return point, no zone);
- a MAVProxy point-list fence (``lat lon`` lines, the return point first).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from pathlib import Path

from ..errors import MissionError, MissionFileError
from ..geometry.safety import fence_zones
from ..mission import GeoCircle, LatLon, MissionItem, Ring, deg_e7
from ..vocabulary import Command, MissionType
from . import checks
from .geojson import geojson_zones, is_geojson
from .mavproxy_files import is_point_fence, is_rally_list, read_point_fence
from .qgc_plan import _geofence, is_plan
from .wpl import HEADER, HOME_CIRCLE_INCLUSION, read_wpl_file

_FORMATS = (
    "a QGC .plan, a GeoJSON FeatureCollection, a QGC WPL 110 fence file or a MAVProxy fence "
    "file ('lat lon' lines)"
)


@dataclass(frozen=True)
class Zones:
    """Inclusion and exclusion zones, as :class:`~uav_planner.mission.Mission` holds them.

    Attributes
    ----------
    fence, no_fly
        Inclusion and exclusion polygons.
    fence_circles, no_fly_circles
        Inclusion and exclusion circles.
    format
        What the file was: ``"plan"``, ``"geojson"``, ``"wpl"`` or ``"mavproxy"``.
    """

    fence: tuple[Ring, ...]
    no_fly: tuple[Ring, ...]
    fence_circles: tuple[GeoCircle, ...]
    no_fly_circles: tuple[GeoCircle, ...]
    format: str


def read_no_fly(path: str | Path, *, home: LatLon | None = None) -> Zones:
    """Read the zones of a ``--no-fly`` file.

    Parameters
    ----------
    path
        A ``.plan``, GeoJSON, WPL fence or MAVProxy point-list fence file.
    home
        ``(lat, lon)`` degrees: the centre of a WPL file's home circles (5005). ``None``: the
        file's own home row.

    Returns
    -------
    Zones
        The file's polygons and circles.

    Raises
    ------
    MissionFileError
        The file is of none of these formats (the message says which it looked like), is
        malformed, or holds no zone.
    """
    path = Path(path)
    text = checks.read_text(path)
    start = text.lstrip()
    first = next(
        (s.strip() for s in text.splitlines() if s.strip() and not s.lstrip().startswith("#")), ""
    )
    if start.startswith(("{", "[")):
        doc = checks.read_json(path)
        if is_plan(doc):
            zones = Zones(*_geofence(path, doc), format="plan")
        elif is_geojson(doc):
            zones = Zones(*geojson_zones(path, doc), format="geojson")
        else:
            raise MissionFileError(
                path,
                "",
                'a JSON file that is neither a QGC .plan ("fileType": "Plan") nor a GeoJSON '
                f"FeatureCollection; the no-fly zones come from {_FORMATS}",
            )
    elif first.startswith("QGC WPL"):
        zones = Zones(*_wpl_zones(path, home), format="wpl")
    elif is_point_fence(text):
        zones = Zones(*_item_zones(path, read_point_fence(path)), format="mavproxy")
    elif is_rally_list(text):
        raise MissionFileError(
            path, "", "is a MAVProxy rally file, not a fence", f"give {_FORMATS}"
        )
    else:
        shown = repr(checks.printable(first, 40))
        looks = f"comma-separated values ({shown})" if "," in first else shown
        what = f"its first line is {looks}" if first else "it is empty"
        raise MissionFileError(path, "", f"not a fence file: {what}", f"give {_FORMATS}")
    if not any((zones.fence, zones.no_fly, zones.fence_circles, zones.no_fly_circles)):
        raise MissionFileError(
            path, "", f"holds no zones (no fence or no-fly polygon or circle) in its {zones.format}"
        )
    return zones


def _item_zones(
    path: Path, items: list[MissionItem], labels: list[str] | None = None
) -> tuple[tuple[Ring, ...], tuple[Ring, ...], tuple[GeoCircle, ...], tuple[GeoCircle, ...]]:
    """The zones of FENCE items, each ring checked as a ``.plan``'s are.

    ``labels`` name the items in messages (``"line 5"``), in place of their index.
    """
    try:
        fence, no_fly, fence_circles, no_fly_circles = fence_zones(items)
    except MissionError as e:
        at = re.fullmatch(r"fence item (\d+)", e.where)
        where = labels[int(at.group(1))] if labels is not None and at else e.where
        raise MissionFileError(path, where, e.what, e.hint) from None
    for k, circle in enumerate((*fence_circles, *no_fly_circles)):
        checks.latlon(path, f"fence circle {k}", *circle.center)
    named = [(f"fence polygon {k}", list(r)) for k, r in enumerate((*fence, *no_fly))]
    checked = checks.rings(path, named)
    return (
        tuple(checked[: len(fence)]),
        tuple(checked[len(fence) :]),
        tuple(fence_circles),
        tuple(no_fly_circles),
    )


def _wpl_zones(
    path: Path, home: LatLon | None
) -> tuple[tuple[Ring, ...], tuple[Ring, ...], tuple[GeoCircle, ...], tuple[GeoCircle, ...]]:
    """The zones of a WPL fence file; a home circle (5005) becomes a circle at home."""
    wf = read_wpl_file(path)
    if wf.mission_type != MissionType.FENCE:
        kind = "mission" if wf.mission_type == MissionType.MISSION else "rally point"
        raise MissionFileError(
            path,
            "",
            f"is a {kind} file ({HEADER} without fence items), not a fence",
            f"give its fence file: {_FORMATS}",
        )
    rows = wf.rows[1:] if wf.home else wf.rows
    if home is None and wf.home and (wf.rows[0].item.x, wf.rows[0].item.y) != (0, 0):
        home = (wf.rows[0].item.lat, wf.rows[0].item.lon)
    items = []
    for row in rows:
        item = row.item
        if item.command == HOME_CIRCLE_INCLUSION:
            if home is None:
                raise MissionFileError(
                    path,
                    f"line {row.line}",
                    "a home-circle fence item (5005) is centred on home, and the file has no "
                    "home row",
                    "give the mission's home, or save the fence with its home row",
                )
            item = replace(
                item,
                command=Command.NAV_FENCE_CIRCLE_INCLUSION,
                x=deg_e7(home[0]),
                y=deg_e7(home[1]),
            )
        items.append(item)
    return _item_zones(path, items, [f"line {row.line}" for row in rows])
