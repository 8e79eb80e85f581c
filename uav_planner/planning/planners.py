"""The named planners: recipes over the one RRT* engine, and the :class:`Planner` API.

A recipe (:mod:`.recipes`) is a sampler factory: ``rrt-star`` samples uniformly;
``informed-rrt-star`` uniformly, then in the informed ellipse (Gammell et al. 2014); the neural
recipes register in :mod:`.neural`. A new planner is a new recipe, never a copied loop.
"""

from __future__ import annotations

import copy
import gc
import math
import time
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from ..errors import OptionsError, PlanningError
from ..geometry.raster import Raster, mean_free_width, obstacle_mask, unet_image
from ..geometry.workspace import Query, Workspace
from ..mission import Mission
from . import neural, shortest  # noqa: F401  (register the neural and the exact recipes)
from .engine import grow_tree
from .metrics import score
from .recipes import RECIPES, ConstantHeatmap, HeatmapPredictor, PlanContext, Recipe, register
from .result import PlanResult, SetupTimes
from .samplers import InformedSampler, UniformSampler
from .search import EngineOptions, Observer, SearchResult, Status, Termination, no_search
from .smoothing import SmoothingOptions, smooth
from .waypoints import corner_stops

STEP_CELLS = 10.0
"""Most default step in U-Net grid cells (the paper's 10 on 224 × 224 maps: 10 m on a 224 m map)."""

STEP_WIDTHS = 2.0
"""Most default step in mean free widths (:func:`mean_free_width`).

Chosen by ``benchmarks/scale_defaults.py`` on held-out maps (cities of 240 m to 1.9 km, paper-style
maps, a 20 km region; none of the benchmark or scale-set seeds) at a 100 ms budget: steps of 0.2–0.8
widths failed on the 1–2 km cities (RRT* 0–2 of 4 on 960 m, 0 of 4 on 1.9 km), 2 widths solved as
often as the longest steps (3 of 4 on 1.9 km) and no map kind did better with longer ones.
"""


FINISH_HISTORY = 8
"""Calls of a :class:`Planner` whose finish (smoothing, the route check, the result) sets how much
of the next call's time budget is kept from its search: the longest of them."""

FIRST_FINISH_SHARE = 0.2
"""Share of the time budget kept for the finish before a planner has finished a route (about
what smoothing and checking took of a 50 ms budget on a 960 m city)."""

ROUNDING_SHARE = 0.1
"""Share of a time budget left, at least, when corners are rounded: a route still taut once the
rest of the budget is spent keeps its corners sharp (:func:`~.smoothing.smooth`), so that merging
short legs, the route check and the result fit in the budget."""

MAX_FINISH_SHARE = 0.5
"""Most of what the set-up left of a time budget that is kept for the finish: the search always
gets the rest."""


PLANNER_ORDER = (
    "rrt-star",
    "informed-rrt-star",
    "neural-rrt-star",
    "neural-informed-rrt-star",
    "shortest",
)
"""How the package's own planners are listed: the paper's order, then the exact planner."""


def list_planners() -> list[str]:
    """The names of every registered planner (``--planner``'s choices).

    The package's own come in :data:`PLANNER_ORDER`, whichever module registered them first;
    any other registered planner follows, in registration order.
    """
    known = [name for name in PLANNER_ORDER if name in RECIPES]
    return known + [name for name in RECIPES if name not in PLANNER_ORDER]


def get_recipe(name: str) -> Recipe:
    """The registered planner ``name``.

    Raises
    ------
    PlanningError
        No planner of that name is registered (the message lists the names).
    """
    if name not in RECIPES:
        raise PlanningError(f"unknown planner {name!r}; choose one of {', '.join(list_planners())}")
    return RECIPES[name]


def default_step(ws: Workspace, raster: Raster) -> float:
    """The default step, metres: the least of :data:`STEP_CELLS` cells and :data:`STEP_WIDTHS` widths.

    On the paper's 224 m maps that is their 10 m (their mean free width is 19–64 m); on a 3.8 km
    city it is about 60 m (a block) instead of 171 m.
    """
    return min(STEP_CELLS * raster.cell_m, STEP_WIDTHS * mean_free_width(ws))


register(
    Recipe("rrt-star", "RRT*: uniform samples over free space", lambda c: UniformSampler(c.ws))
)
register(
    Recipe(
        "informed-rrt-star",
        "Informed RRT*: uniform, then uniform in the informed ellipse once a path exists",
        lambda c: InformedSampler(c.ws, c.query),
    )
)


@dataclass(frozen=True)
class PlannerOptions:
    """Everything that shapes one planning request (lengths in metres, times in seconds).

    Attributes
    ----------
    iterations
        RRT* iterations (samples).
    step_m
        Steering step; ``None``: :func:`default_step` (10 m on a 224 m benchmark map).
    rewire_radius_m
        Rewiring radius; ``None``: the step; ``"auto"``: Karaman–Frazzoli, capped at the step.
    goal_tolerance_m
        Distance from which a node connects to the goal; ``None``: the step.
    steer_candidates
        Nodes tried, nearest first, to steer from when the nearest one's motion is blocked
        (1: textbook RRT*); see :class:`~.search.EngineOptions`.
    time_budget_s
        Wall-clock budget of a :meth:`Planner.plan` call, seconds, counted from the call to its
        return: the workspace (when a mission is passed; a workspace passed in was built
        before), the raster, model inference and the sampler's set-up, the search, then
        smoothing, the route check and the result. The search stops early by the time that
        last part took on this planner's recent calls (:data:`FINISH_HISTORY`). ``None``: none.
    stop_at_first
        Stop at the first solution.
    alpha
        Weight α of the learned distribution (neural planners).
    smoothing
        Shortcut and corner rounding options.
    exact_floor
        When a sampling search ends without a path, answer the query with the exact planner
        (``shortest``) before saying there is none: the route is then the exact planner's
        (:attr:`PlanResult.floor`), and :attr:`PlanResult.sampled` tells the two apart. With a
        time budget it runs only where it fits: the search stopped before the budget did, and
        the workspace's navigation mesh is built already (:func:`.shortest.navigation_mesh`).
    budget_covers_finish
        Whether ``time_budget_s`` bounds smoothing, the route check and the result too (the
        default: a promise about when the call returns). ``False`` bounds the set-up and the
        search only, as OMPL's termination conditions bound ``solve()`` and not the path's
        simplification: the benchmark's timed pass, where it runs beside OMPL.

    Raises
    ------
    OptionsError
        A value is NaN, infinite or out of range (also a :class:`ValueError`).
    """

    iterations: int = 1000
    step_m: float | None = None
    rewire_radius_m: float | Literal["auto"] | None = None
    goal_tolerance_m: float | None = None
    steer_candidates: int = EngineOptions.steer_candidates
    time_budget_s: float | None = None
    stop_at_first: bool = False
    alpha: float = 0.5
    smoothing: SmoothingOptions = field(default_factory=SmoothingOptions)
    exact_floor: bool = True
    budget_covers_finish: bool = True

    def __post_init__(self) -> None:
        if not 0.0 <= self.alpha <= 1.0:
            raise OptionsError(f"alpha must be in [0, 1], got {self.alpha}")
        if self.iterations < 1:
            raise OptionsError(f"iterations must be ≥ 1, got {self.iterations}")
        if self.steer_candidates < 1:
            raise OptionsError(f"steer candidates must be ≥ 1, got {self.steer_candidates}")
        for name, unit in (("step_m", "m"), ("goal_tolerance_m", "m"), ("time_budget_s", "s")):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise OptionsError(f"{name} must be a finite > 0 {unit} or None, got {v}")
        r = self.rewire_radius_m
        if r is not None and r != "auto" and not (math.isfinite(r) and r > 0):
            raise OptionsError(f"rewire_radius_m must be a finite > 0 m, 'auto' or None, got {r!r}")


class Planner:
    """A named planner, built once and called for many queries (the heatmap model loads once).

    Parameters
    ----------
    name
        One of :func:`list_planners`: ``rrt-star``, ``informed-rrt-star``, ``neural-rrt-star``,
        ``neural-informed-rrt-star``.
    options
        Planner options; keyword arguments override single fields.
    seed
        Seed of a fresh ``numpy.random.Generator`` per :meth:`plan` call (same seed, same path).
    model
        A heatmap model with ``predict(image) -> (224, 224)`` probabilities; loaded when a
        neural recipe needs one and none is given.
    weights
        The weights file (from ``uav-planner train``) that model is loaded from; ``None`` for
        the shipped weights.

    Raises
    ------
    PlanningError
        Unknown planner name.
    OptionsError
        Invalid options (a :class:`PlanningError`, exit code 2).
    """

    def __init__(
        self,
        name: str = "rrt-star",
        options: PlannerOptions | None = None,
        *,
        seed: int | None = 0,
        model: HeatmapPredictor | None = None,
        weights: Path | None = None,
        **overrides: object,
    ) -> None:
        self.recipe = get_recipe(name)
        try:
            self.options = _replace(options or PlannerOptions(), overrides)
        except (TypeError, ValueError) as e:
            raise OptionsError(f"invalid planner options: {e}") from None
        self.seed = seed
        self.model: HeatmapPredictor | None = model
        self._finish_s: deque[float] = deque(maxlen=FINISH_HISTORY)
        if self.recipe.needs_model and self.model is None:
            from ..heatmap.infer import HeatmapModel

            self.model = HeatmapModel.load(path=weights)
        _compile_once(self)

    @property
    def name(self) -> str:
        """The recipe name."""
        return self.recipe.name

    def plan(
        self,
        target: Mission | Workspace,
        *,
        start: ArrayLike | None = None,
        goal: ArrayLike | None = None,
        altitude_m: float | None = None,
        rng: np.random.Generator | None = None,
        observer: Observer | None = None,
        workspace: Workspace | None = None,
    ) -> PlanResult:
        """Plan a route: ``plan(workspace, start=..., goal=...)``, or ``plan(mission)`` in one call.

        Parameters
        ----------
        target
            A workspace built once for many queries, or a mission (its workspace is built here,
            inside the timed part, and its home and goal are the query's defaults).
        start, goal
            ``(east, north)`` metres in the workspace's frame; required with a workspace.
        altitude_m
            Flight altitude above home, metres (default: the mission's, or its source's).
        rng
            Random generator for this run (default: a fresh one from the planner's seed).
        observer
            Told of the search's progress (e.g. a :class:`~uav_planner.viz.record.RerunRecorder`).
        workspace
            With a mission: its workspace, built already (:func:`~uav_planner.io.load_checked`),
            planned in instead of a new one (its build then counts in no setup time).

        Raises
        ------
        MissionError
            The start or goal is not in free space (named in the user's terms).
        PlanningError
            No start or goal for a workspace, ``workspace=`` with a workspace, or the smoothed
            path failed the route checker (a bug; nothing is output).
        OptionsError
            The step is too fine for this map (see :data:`~.engine.MAX_GRID_CELLS`), or the
            smoothed route would pass ``smoothing.max_waypoints``. A set-up (workspace, raster,
            inference) that spends the whole ``time_budget_s`` is not an error here: the run
            has status :attr:`~.search.Status.BUDGET_SPENT` and no search (see
            :func:`~.result.budget_spent`).
        """
        # No garbage-collector pause inside the timed part: a full collection of a process
        # holding torch takes tens of ms, a whole budget. It runs after, if it is due.
        with _gc_paused():
            t0 = time.perf_counter()
            if isinstance(target, Workspace):
                if start is None or goal is None:
                    raise PlanningError("plan(workspace, ...) needs start= and goal= (metres)")
                if workspace is not None:
                    raise PlanningError("plan(workspace, ...) takes no workspace=")
                ws = target
            else:
                ws = workspace if workspace is not None else Workspace.from_mission(target)
                as_given = start is None and goal is None and altitude_m is None
                home, end = (
                    ws.frame.point_to_local(target.home),
                    ws.frame.point_to_local(target.goal),
                )
                start = home if start is None else start
                goal = end if goal is None else goal
            built = 0.0 if isinstance(target, Workspace) else time.perf_counter() - t0
            setup = SetupTimes(workspace_s=built)
            query = ws.query(start, goal)
            ctx, inference, setup = self._context(ws, query, setup)
            make, solve = self.recipe.make_sampler, self.recipe.solve
            sampler = make(ctx) if make is not None else None
            setup = replace(setup, inference_s=inference.seconds)
            setup = replace(setup, sampler_s=time.perf_counter() - t0 - setup.total_s)
            engine, term = self._search_limits(ctx, time.perf_counter() - t0)
            rng = rng if rng is not None else np.random.default_rng(self.seed)
            if term is None:
                search = no_search(query, Status.BUDGET_SPENT)
            elif sampler is not None:
                search = grow_tree(ws, query, sampler, rng, engine, term, observer)
            else:
                assert solve is not None  # a recipe has one of the two
                search = solve(ws, query, observer)
            floor = self._floor(ws, query, search, term, time.perf_counter() - t0)
            finish_t0 = time.perf_counter()
            planning_time = finish_t0 - t0
        route = floor if floor is not None and floor.success else search
        raw = route.path
        budget = self.options.time_budget_s
        rounding_by = None
        if budget is not None and self.options.budget_covers_finish:
            rounding_by = t0 + (1.0 - ROUNDING_SHARE) * budget
        smoothed, stops = _smoothed(ws, route, self.options.smoothing, rounding_by)
        if isinstance(target, Mission) and as_given:
            mission = target
        else:
            mission = ws.to_mission(query, altitude_m=altitude_m)
        result = PlanResult(
            planner=self.name,
            workspace=ws,
            query=query,
            mission=mission,
            search=search,
            raw_path=raw,
            smoothed_path=smoothed,
            raw=score(ws, query, raw),
            smoothed=score(ws, query, smoothed),
            planning_time_s=planning_time,
            inference_time_s=setup.inference_s,
            raster=ctx.raster,
            heatmap=inference.result,
            setup=setup,
            acceptance_radius_m=self.options.smoothing.acceptance_radius_m,
            stops=stops,
            floor=floor,
        )
        done = time.perf_counter()
        if route.success:  # an empty route's finish says nothing about the next one's
            self._finish_s.append(done - finish_t0)
        return replace(result, total_time_s=done - t0)

    def _floor(
        self,
        ws: Workspace,
        query: Query,
        search: SearchResult,
        term: Termination | None,
        elapsed_s: float,
    ) -> SearchResult | None:
        """The exact planner's answer to ``query`` when the sampling ``search`` found no path.

        ``None`` where the floor does not apply: the option is off, the recipe is exact, or
        the search succeeded. With a time budget (``elapsed_s`` seconds of it spent so far), only
        where it fits: time is left after the finish's share, and the workspace's navigation
        mesh is built already (:func:`~.shortest.mesh_ready`; building one can take longer than
        a budget, querying it takes milliseconds).
        """
        if (
            not self.options.exact_floor
            or self.recipe.solve is not None
            or search.success
            or term is None
        ):
            return None
        budget = self.options.time_budget_s
        if budget is not None and (
            budget - elapsed_s <= self._finish_estimate_s(budget) or not shortest.mesh_ready(ws)
        ):
            return None
        return shortest.solve(ws, query, None)

    def _finish_estimate_s(self, budget_s: float) -> float:
        """Seconds smoothing, the route check and the result will take, for a ``budget_s`` call.

        The most they took over this planner's last :data:`FINISH_HISTORY` calls that found a
        route; :data:`FIRST_FINISH_SHARE` of the budget before the first; 0 where the budget does
        not cover them (:attr:`PlannerOptions.budget_covers_finish`).
        """
        if not self.options.budget_covers_finish:
            return 0.0
        return max(self._finish_s, default=FIRST_FINISH_SHARE * budget_s)

    def _context(
        self, ws: Workspace, query: Query, setup: SetupTimes
    ) -> tuple[PlanContext, _Inference, SetupTimes]:
        """The recipe's context for ``query``: the grid and, for a neural recipe, the model.

        The model runs when the recipe asks for its heatmap (:meth:`PlanContext.model_heatmap`),
        at most once; returned with ``setup``'s raster time filled in (seconds).
        """
        t0 = time.perf_counter()
        raster = ws.cached("raster", lambda: Raster.for_workspace(ws))
        occ = None
        inference = _Inference()
        if self.recipe.needs_model and self.model is not None:
            occ = obstacle_mask(ws, raster)
            inference = _Inference(self.model, unet_image(ws, query, raster, occ))
        o = self.options
        ctx = PlanContext(
            ws=ws,
            query=query,
            raster=raster,
            step_m=o.step_m if o.step_m is not None else default_step(ws, raster),
            alpha=o.alpha,
            predict=inference.heatmap if inference.model is not None else None,
            obstacles=occ,
        )
        return ctx, inference, replace(setup, raster_s=time.perf_counter() - t0)

    def _search_limits(
        self, ctx: PlanContext, elapsed_s: float
    ) -> tuple[EngineOptions, Termination | None]:
        """The engine's options and its termination: the budget less the ``elapsed_s`` seconds.

        The search's share also leaves out the finish's (:meth:`_finish_estimate_s`, at most
        :data:`MAX_FINISH_SHARE` of what is left). The termination is ``None`` when the set-up
        spent the whole budget.

        Raises
        ------
        OptionsError
            An option is out of range.
        """
        o = self.options
        step = ctx.step_m
        radius = o.rewire_radius_m if o.rewire_radius_m is not None else step
        budget = None
        if o.time_budget_s is not None:
            budget = o.time_budget_s - elapsed_s
            if budget > 0:  # a spent budget stays spent: nothing is kept for a finish
                kept = self._finish_estimate_s(o.time_budget_s)
                budget -= min(kept, MAX_FINISH_SHARE * budget)
        try:
            engine = EngineOptions(
                step_m=step,
                rewire_radius_m=radius,
                goal_tolerance_m=o.goal_tolerance_m,
                steer_candidates=o.steer_candidates,
            )
            if budget is not None and budget <= 0:
                return engine, None
            term = Termination(
                iterations=o.iterations, time_s=budget, first_solution=o.stop_at_first
            )
        except ValueError as e:
            raise OptionsError(f"invalid planner options: {e}") from None
        return engine, term


class _Inference:
    """The model's heatmap of one image, computed when first asked for, and how long it took.

    Parameters
    ----------
    model, image
        The heatmap model and its ``(3, 224, 224)`` input (``None``: no model).
    """

    def __init__(
        self, model: HeatmapPredictor | None = None, image: NDArray[np.float32] | None = None
    ) -> None:
        self.model, self.image = model, image
        self.result: NDArray[np.float32] | None = None
        self.seconds = 0.0

    def heatmap(self) -> NDArray[np.float32]:
        """The ``(224, 224)`` heatmap (the model runs on the first call)."""
        if self.result is None:
            assert self.model is not None and self.image is not None
            t0 = time.perf_counter()
            self.result = self.model.predict(self.image)
            self.seconds = time.perf_counter() - t0
        return self.result


def _smoothed(
    ws: Workspace, search: SearchResult, options: SmoothingOptions, rounding_by: float | None
) -> tuple[NDArray[np.float64], tuple[int, ...]]:
    """The search's path smoothed and checked again, and the corners flown to exactly.

    Without a path, the (empty) raw path and no stops. Corners are rounded only if the path is
    taut before ``rounding_by`` (:func:`time.perf_counter` seconds; ``None``: always).
    """
    if not search.success:
        return search.path, ()
    smoothed = smooth(ws, search.path, options, deadline=rounding_by)
    ws.check_route(smoothed)
    return smoothed, corner_stops(ws, smoothed, options.acceptance_radius_m)


@contextmanager
def _gc_paused() -> Iterator[None]:
    """Hold off Python's cyclic garbage collector for the duration (restored as it was)."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


_COMPILED: set[tuple[str, bool]] = set()
"""``(recipe, narrow)`` of the warm-up plans made in this process (see :func:`_compile_once`)."""


def _compile_once(planner: Planner) -> None:
    """Plan once on a small map, the first time a recipe is built in a process.

    That way numba's compilation (seconds on a new machine, then read from its cache) never
    counts as planning time. A neural recipe plans it with :class:`~.recipes.ConstantHeatmap`:
    the same compiled code, without a forward pass of the model (which warms itself up once
    when loaded).

    Only what a plan is sure to use is compiled: a neural recipe without a time budget warms up
    on an open map, where the heatmap guides alone. A narrow map's corridor search (an A* over
    the grid, 1.8 s of the 18 s a first plan compiled) is then compiled by the first plan that
    needs it, and counts in its planning time; with a time budget, which that would spend, the
    warm-up map is narrow, so that the corridor is compiled here as well.
    """
    narrow = not planner.recipe.needs_model or planner.options.time_budget_s is not None
    if (planner.name, True) in _COMPILED or (planner.name, narrow) in _COMPILED:
        return
    if narrow:
        # Four blocks by four, 10 m streets: coarse enough for the neural recipes' corridor.
        blocks = [
            shapely.box(x, y, x + 40.0, y + 40.0)
            for x in range(5, 200, 50)
            for y in range(5, 200, 50)
        ]
    else:
        blocks = [shapely.box(70.0, 70.0, 130.0, 130.0)]  # across the diagonal; 70 m mean width
    ws = Workspace.from_local(shapely.box(0.0, 0.0, 200.0, 200.0), blocks)
    # Without the time budget, which a slow first compilation would spend (and refuse).
    warm = copy.copy(planner)
    warm._finish_s = deque(maxlen=FINISH_HISTORY)  # the warm-up's finish says nothing of a query
    warm.options = replace(
        planner.options,
        time_budget_s=None,
        iterations=min(planner.options.iterations, 1000),
        exact_floor=False,  # a warm-up without a path must not compile the exact planner (18 s)
    )
    if planner.model is not None:
        warm.model = ConstantHeatmap()
    warm.plan(ws, start=(2, 2), goal=(198, 198), rng=np.random.default_rng(0))
    _COMPILED.add((planner.name, narrow))


def _replace(options: PlannerOptions, overrides: dict[str, object]) -> PlannerOptions:
    return replace(options, **overrides) if overrides else options  # type: ignore[arg-type]
