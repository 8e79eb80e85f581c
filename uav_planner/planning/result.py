"""What a plan call returns: :class:`PlanResult`, with its metrics and serialisation.

:class:`SetupTimes` says where the set-up's time went; :func:`budget_spent` is the error of a run
whose set-up spent its whole budget.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import OptionsError, PlanningError
from ..geometry.raster import Raster
from ..geometry.workspace import Query, Workspace
from ..items import DEFAULT_STYLE, RouteStyle, route_items
from ..mission import Mission, MissionItem
from .metrics import PathMetrics
from .search import SearchResult
from .smoothing import SmoothingOptions


@dataclass(frozen=True)
class SetupTimes:
    """Where a plan call's time went before the search began, seconds.

    Attributes
    ----------
    workspace_s
        Building the workspace (0 for a workspace passed in, built before the call).
    raster_s
        The U-Net grid and its obstacle cells (0 once cached on the workspace).
    inference_s
        The model's heatmap (0 for classical planners).
    sampler_s
        The sampler's set-up (e.g. the heatmap's pixel order).
    """

    workspace_s: float = 0.0
    raster_s: float = 0.0
    inference_s: float = 0.0
    sampler_s: float = 0.0

    @property
    def total_s(self) -> float:
        """All of it, seconds."""
        return self.workspace_s + self.raster_s + self.inference_s + self.sampler_s

    def describe(self) -> str:
        """One line, e.g. ``workspace 150 ms, raster 10.2 ms, inference 12.5 ms, sampler 0.81 ms``."""
        parts = (
            ("workspace", self.workspace_s),
            ("raster", self.raster_s),
            ("inference", self.inference_s),
            ("sampler", self.sampler_s),
        )
        return ", ".join(f"{name} {_ms(t)}" for name, t in parts)


@dataclass(frozen=True)
class PlanResult:
    """One planned route.

    Attributes
    ----------
    planner
        Recipe name.
    workspace
        The environment it was planned in (local metres).
    query
        Its start and goal, metres.
    mission
        The mission the route flies (WGS84): the one planned, or one made from the workspace and
        the query (:meth:`~uav_planner.geometry.workspace.Workspace.to_mission`).
    search
        The engine's result (tree, logs, costs): the sampling search, or the exact one.
    raw_path, smoothed_path
        ``(k, 2)`` metres; empty unless solved. The smoothed path passed the route checker. The
        raw path is the exact planner's where :attr:`floor` found the route.
    raw, smoothed
        Their metrics.
    planning_time_s
        Wall time from the call to the end of the search, seconds: the workspace (when a mission
        was passed), the raster, model inference, the sampler and the search; smoothing excluded,
        as in the paper.
    inference_time_s
        Model inference time within it, seconds (0 for classical planners).
    raster
        The U-Net grid.
    heatmap
        The model's probability map, if one was used.
    acceptance_radius_m
        The waypoint acceptance radius the route was smoothed for, metres (no leg is shorter,
        and the corners the vehicle cuts within it stay free); the default of
        :meth:`mission_items`.
    stops
        Indices into ``smoothed_path`` of the waypoints the vehicle must reach exactly (a hold)
        because turning within the acceptance radius there would cut into a zone
        (:func:`~.smoothing.corner_stops`).
    setup
        The part of :attr:`planning_time_s` before the search began.
    floor
        The exact planner's answer when the sampling search ended without a path
        (:attr:`PlannerOptions.exact_floor`); ``None`` when it did not run.
    total_time_s
        Wall time of the whole call, seconds: :attr:`planning_time_s` (and the floor), then
        smoothing, the route check and the result; what a time budget bounds.
    """

    planner: str
    workspace: Workspace
    query: Query
    mission: Mission
    search: SearchResult
    raw_path: NDArray[np.float64]
    smoothed_path: NDArray[np.float64]
    raw: PathMetrics
    smoothed: PathMetrics
    planning_time_s: float
    inference_time_s: float
    raster: Raster
    heatmap: NDArray[np.float32] | None = None
    acceptance_radius_m: float = SmoothingOptions.acceptance_radius_m
    stops: tuple[int, ...] = ()
    setup: SetupTimes = field(default_factory=SetupTimes)
    floor: SearchResult | None = None
    total_time_s: float = 0.0

    @property
    def success(self) -> bool:
        """Whether a collision-free path to the goal was found (by the search or the floor)."""
        route = self.floor if self.floor is not None and self.floor.success else self.search
        return route.success and self.raw.success

    @property
    def sampled(self) -> bool:
        """Whether the search itself found the path (the paper's success, without the floor)."""
        return self.search.success and (self.floor is None or not self.floor.success)

    def waypoints(self) -> NDArray[np.float64]:
        """``(k, 3)`` ``[lat °, lon °, altitude m above home]`` of the smoothed path."""
        ll = self.workspace.frame.to_geo(self.smoothed_path)
        return np.column_stack([ll, np.full(len(ll), self.mission.altitude_m)])

    def to_dict(self) -> dict[str, Any]:
        """The result as JSON-ready values (what ``plan --json`` prints).

        Keys: ``planner, success, exact_floor, path_length_m, raw_path_length_m,
        smoothness_rad, planning_time_s, iterations, waypoints`` (``[[lat °, lon °, alt m],
        ...]`` to 1e-8° and 1 mm); lengths in metres (of the smoothed path; ``raw_`` before
        smoothing), ``None`` without a path; ``exact_floor`` is true where the route is the
        exact planner's because the sampling search found none.
        """
        ok = self.success
        return {
            "planner": self.planner,
            "success": ok,
            "exact_floor": ok and not self.sampled,
            "path_length_m": round(self.smoothed.length_m, 3) if ok else None,
            "raw_path_length_m": round(self.raw.length_m, 3) if ok else None,
            "smoothness_rad": round(self.smoothed.smoothness_rad, 4) if ok else None,
            "planning_time_s": round(self.planning_time_s, 6),
            "iterations": self.search.iterations,
            "waypoints": [
                [round(float(lat), 8), round(float(lon), 8), round(float(alt), 3)]
                for lat, lon, alt in self.waypoints()
            ]
            if ok
            else [],
        }

    def mission_items(self, *, style: RouteStyle = DEFAULT_STYLE) -> list[MissionItem]:
        """The route as mission items (see :func:`~uav_planner.items.route_items`).

        ``style``'s acceptance radius defaults to the one the route was smoothed for
        (:attr:`acceptance_radius_m`; a larger one would make the autopilot skip waypoints).

        Raises
        ------
        PlanningError
            No route was found, or the route fails the route checker.
        """
        if not self.success:
            raise PlanningError(f"{self.planner} found no path, so there are no mission items")
        self.workspace.check_route(self.smoothed_path)
        radius = style.acceptance_radius(self.acceptance_radius_m)
        return route_items(
            self.waypoints()[:, :2],
            self.mission,
            style=replace(style, acceptance_radius_m=radius),
            stops=self.stops,
        )


def budget_spent(budget_s: float, setup: SetupTimes) -> OptionsError:
    """The one-line error for a run whose set-up spent its whole ``budget_s`` seconds.

    :meth:`Planner.plan` returns such a run (status :attr:`~.search.Status.BUDGET_SPENT`, no
    search) rather than raising, so that a benchmark counts it as a failed run; ``plan`` on the
    command line raises this.
    """
    took = _ms(setup.total_s)
    return OptionsError(
        f"the time budget (time_budget_s, --time-budget) of {budget_s:g} s is spent before the "
        f"search starts: the set-up took {took} ({setup.describe()}); give a budget above "
        f"{took}, or plan on a workspace built once"
    )


def _ms(seconds: float) -> str:
    """``seconds`` in milliseconds to 3 significant figures, e.g. ``"12.3 ms"``."""
    return f"{1e3 * seconds:.3g} ms"
