"""Local-frame maps in metres (benchmarks, tests), placed at a nominal origin.

The origin is :data:`~uav_planner.geometry.frames.LOCAL_MAP_ORIGIN`.

Schema (extra keys are ignored; ``category`` is read when present)::

    {"name": str, "frame": "local", "fence": [[x, y], ...], "no_fly": [[[x, y], ...], ...],
     "start": [x, y], "goal": [x, y], "altitude_m": 30.0, "clearance_m": 0.0}

x is east and y north, in metres.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MissionError, MissionFileError
from ..geometry.frames import LOCAL_MAP_ORIGIN, LocalFrame
from ..mission import DEFAULT_ALTITUDE_M, DEFAULT_CLEARANCE_M, Mission, MissionInfo
from . import checks
from .atomic import write_text


def is_local_map(doc: Any) -> bool:
    """Whether a parsed JSON document claims to be a local-frame map."""
    return isinstance(doc, dict) and doc.get("frame") == "local"


def parse_local_map(path: Path, doc: dict[str, Any]) -> Mission:
    """Turn a parsed local map into a :class:`Mission` (WGS84 around the nominal origin)."""
    frame = LocalFrame(*LOCAL_MAP_ORIGIN)
    for key in ("fence", "start", "goal"):
        if key not in doc:
            raise MissionFileError(path, key, f"missing; a local map needs {key!r}")

    budget = checks.Budget(path)

    def xy(where: str, value: Any) -> tuple[float, float]:
        return checks.pair(path, where, value, checks.MAX_DISTANCE_M)

    def vertices(where: str, value: Any) -> tuple[str, list[tuple[float, float]]]:
        if not isinstance(value, list):
            raise MissionFileError(path, where, "expected a list of [x, y] vertices")
        budget.zone(where, len(value))
        return where, checks.pairs(path, where, value, checks.MAX_DISTANCE_M)

    no_fly = doc.get("no_fly", [])
    if not isinstance(no_fly, list):
        raise MissionFileError(path, "no_fly", "expected a list of polygons")
    start = xy("start", doc["start"])
    goal = xy("goal", doc["goal"])
    name = checks.name(path, "name", doc.get("name", path.stem[:256]))
    altitude = checks.flight_altitude(path, "altitude_m", doc.get("altitude_m", DEFAULT_ALTITUDE_M))
    clearance = checks.clearance(path, "clearance_m", doc.get("clearance_m", DEFAULT_CLEARANCE_M))
    named = [vertices("fence", doc["fence"])]
    named += [vertices(f"no_fly[{i}]", z) for i, z in enumerate(no_fly)]
    rings = checks.rings(path, named)
    # One conversion of every point: pymap3d costs about 0.3 ms a call, whatever its size.
    geo = frame.to_geo(np.asarray([start, goal, *(p for r in rings for p in r)])).tolist()
    home_ll, goal_ll = geo[0], geo[1]
    ends = np.cumsum([2] + [len(r) for r in rings]).tolist()
    geo_rings = [tuple((a, b) for a, b in geo[i:j]) for i, j in itertools.pairwise(ends)]
    return Mission(
        name=name,
        home=(home_ll[0], home_ll[1]),
        goal=(goal_ll[0], goal_ll[1]),
        altitude_m=altitude,
        clearance_m=clearance,
        fence=(geo_rings[0],),
        no_fly=tuple(geo_rings[1:]),
        origin=LOCAL_MAP_ORIGIN,
        category=checks.name(path, "category", doc.get("category", "")),
        local_frame=True,
        info=MissionInfo(format="local"),
        clearance_source="file" if doc.get("clearance_m") is not None else "default",
    )


def local_map_doc(mission: Mission) -> dict[str, Any]:
    """A mission as a local-map document (metres in the mission's own local frame).

    A local map is read back at the nominal origin :data:`LOCAL_MAP_ORIGIN`, so its metres always
    survive the round trip and its lat/lon do when the mission's origin is that origin (as for
    every mission read from a local map). Rally points are not part of the schema.

    Raises
    ------
    MissionError
        The mission has circles or more than one fence polygon, which the schema cannot hold.
    """
    if mission.fence_circles or mission.no_fly_circles:
        raise MissionError("circles", "a local map holds polygons only", "use a .plan or GeoJSON")
    if len(mission.fence) != 1:
        raise MissionError(
            "fence", f"a local map holds one fence polygon, not {len(mission.fence)}"
        )
    frame = LocalFrame(*mission.frame_origin)

    def local(points: Any) -> list[list[float]]:
        return frame.to_local(np.asarray(points, dtype=np.float64)).tolist()

    doc: dict[str, Any] = {
        "name": mission.name,
        "frame": "local",
        "fence": local(mission.fence[0]),
        "no_fly": [local(ring) for ring in mission.no_fly],
        "start": local(mission.home),
        "goal": local(mission.goal),
        "altitude_m": mission.altitude_m,
        "clearance_m": mission.clearance_m,
    }
    if mission.category:
        doc["category"] = mission.category
    return doc


def write_local_map(path: str | Path, doc: dict[str, Any]) -> None:
    """Write a local-map document as JSON (atomically: a temporary file, then a rename)."""
    write_text(Path(path), json.dumps(doc, indent=1) + "\n")
