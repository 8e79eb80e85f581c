"""uav-planner: safe, short, smooth UAV routes around no-fly zones, planned by RRT*, Neural RRT*
and Neural Informed RRT*, and sent to autopilots over MAVLink."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("uav-planner")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

from .errors import (
    MavlinkError,
    MavlinkResult,
    MissionError,
    MissionFileError,
    ModelError,
    PlanningError,
    UavPlannerError,
)
from .geometry.workspace import Workspace
from .io import load_mission
from .mission import GeoCircle, Mission

__all__ = [
    "GeoCircle",
    "MavlinkError",
    "MavlinkResult",
    "Mission",
    "MissionError",
    "MissionFileError",
    "ModelError",
    "PlanningError",
    "UavPlannerError",
    "Workspace",
    "__version__",
    "load_mission",
]
