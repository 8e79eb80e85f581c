"""uav-planner: safe, short, smooth UAV routes around no-fly zones, sent over MAVLink.

The routes are planned by RRT*, Neural RRT* and Neural Informed RRT*, and sent to autopilots over
MAVLink.
"""

from __future__ import annotations

import importlib
import logging
from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING, Any

try:
    __version__ = version("uav-planner")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

from ._jit_cache import drop_stale_cache
from .autopilots import Conventions
from .errors import (
    ActionError,
    ActionResult,
    MavlinkError,
    MavlinkResult,
    MissionError,
    MissionFileError,
    ModelError,
    PlanningError,
    UavPlannerError,
)
from .geometry.workspace import Query, Workspace
from .io import add_no_fly, load_mission
from .io.export import write_mission, write_routed
from .io.zones import load_zones
from .items import RouteStyle, fence_items, rally_items, route_items
from .mission import (
    ComplexItem,
    Entry,
    FinalAction,
    Flavour,
    GeoCircle,
    Mission,
    MissionInfo,
    MissionItem,
)
from .planning.camera import CameraCalc
from .planning.corridor import CorridorOptions, corridor
from .planning.missions import check_legs, route_mission
from .planning.planners import Planner, PlannerOptions, get_recipe, list_planners
from .planning.recipes import Recipe
from .planning.regenerate import regenerate_survey, survey_blocked
from .planning.replan import NoRoute, Replan, Replanner
from .planning.result import PlanResult
from .planning.route_report import LegReport, MissionRoute
from .planning.search import Observer, SearchResult, Status
from .planning.smoothing import SmoothingOptions
from .planning.survey import SurveyOptions, SurveyResult, survey
from .terrain import Terrain, TerrainOptions, TerrainReport, apply_terrain
from .track import Leg, legs
from .vocabulary import Autopilot, Command, Frame, MissionType

if TYPE_CHECKING:
    from .mavlink.client import Vehicle
    from .mavlink.discovery import connect

# Before any JIT-compiled kernel is loaded from numba's cache (nothing runs one on import).
drop_stale_cache()

# A library's logger: silent unless the application configures logging (the Python HOWTO's rule).
logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = [
    "ActionError",
    "ActionResult",
    "Autopilot",
    "CameraCalc",
    "Command",
    "ComplexItem",
    "Conventions",
    "CorridorOptions",
    "Entry",
    "FinalAction",
    "Flavour",
    "Frame",
    "GeoCircle",
    "Leg",
    "LegReport",
    "MavlinkError",
    "MavlinkResult",
    "Mission",
    "MissionError",
    "MissionFileError",
    "MissionInfo",
    "MissionItem",
    "MissionRoute",
    "MissionType",
    "ModelError",
    "NoRoute",
    "Observer",
    "PlanResult",
    "Planner",
    "PlannerOptions",
    "PlanningError",
    "Query",
    "Recipe",
    "Replan",
    "Replanner",
    "RouteStyle",
    "SearchResult",
    "SmoothingOptions",
    "Status",
    "SurveyOptions",
    "SurveyResult",
    "Terrain",
    "TerrainOptions",
    "TerrainReport",
    "UavPlannerError",
    "Vehicle",
    "Workspace",
    "__version__",
    "add_no_fly",
    "apply_terrain",
    "check_legs",
    "connect",
    "corridor",
    "fence_items",
    "get_recipe",
    "legs",
    "list_planners",
    "load_mission",
    "load_zones",
    "rally_items",
    "regenerate_survey",
    "route_items",
    "route_mission",
    "survey",
    "survey_blocked",
    "write_mission",
    "write_routed",
]

_LAZY_MODULES = {"record": ".viz.record", "plot": ".viz.plot", "profile": ".viz.profile"}
"""Submodules reachable as attributes (``up.record.RerunRecorder``) but imported only when first
used: they pull in rerun and matplotlib, which planning alone does not need."""

_LAZY_NAMES = {"Vehicle": ".mavlink.client", "connect": ".mavlink.discovery"}
"""Names imported from their module when first used: the MAVLink client pulls in pymavlink's
``mavutil``, which planning and file I/O do not need."""


def __getattr__(name: str) -> Any:
    if name in _LAZY_MODULES:
        value: Any = importlib.import_module(_LAZY_MODULES[name], __name__)
    elif name in _LAZY_NAMES:
        value = getattr(importlib.import_module(_LAZY_NAMES[name], __name__), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value
