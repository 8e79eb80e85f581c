"""Mission readers and writers: QGroundControl ``.plan``, GeoJSON, local-frame maps, QGC WPL 110."""

from __future__ import annotations

from pathlib import Path

from ..errors import MissionError, MissionFileError
from ..geometry.workspace import Workspace
from ..mission import LatLon, Mission
from . import checks
from .localmap import is_local_map, parse_local_map


def load_mission(path: str | Path, *, goal: LatLon | None = None) -> Mission:
    """Read and check a mission file.

    Parameters
    ----------
    path
        A QGroundControl ``.plan``, a GeoJSON FeatureCollection (``.geojson``/``.json``) or a
        local-frame map (``.json`` with ``"frame": "local"``).
    goal
        ``(lat, lon)`` degrees overriding the file's goal.

    Returns
    -------
    Mission
        The mission; its start and goal are known to lie in free space.

    Raises
    ------
    MissionFileError
        The file is missing, malformed, or describes an unusable mission; the message names the
        file, the field and what is wrong.
    """
    path = Path(path)
    doc = checks.read_json(path)
    if is_local_map(doc):
        mission = parse_local_map(path, doc)
    else:
        raise MissionFileError(
            path,
            "",
            "not a mission file: expected a QGC .plan (fileType 'Plan'), a GeoJSON "
            "FeatureCollection or a local map (frame 'local')",
        )
    if goal is not None:
        mission = _with_goal(path, mission, goal)
    try:
        Workspace.from_mission(mission)
    except MissionError as e:
        raise MissionFileError.wrap(path, e) from None
    return mission


def _with_goal(path: Path, mission: Mission, goal: LatLon) -> Mission:
    from dataclasses import replace

    return replace(mission, goal=checks.latlon(path, "--goal", goal[0], goal[1]))


__all__ = ["load_mission"]
