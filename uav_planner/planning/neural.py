"""Neural RRT* and Neural Informed RRT*: the U-Net's heatmap as a sampling distribution.

``neural-rrt-star`` samples ``x ~ α·P + (1 − α)·U(free)`` (the paper's eq. 1).
``neural-informed-rrt-star`` does the same until a path of cost ``c_best`` exists, then samples
``x ~ α·(P restricted to the informed ellipse, renormalised) + (1 − α)·U(ellipse)``; when P has
almost no mass left in the ellipse it samples the ellipse uniformly. Both are recipes over the
one RRT* engine.

At scale (:func:`guidance`). The model was trained on 224 m maps of 1 m cells, where the free
space is 19–64 cells wide on average; on a 960 m city the 224 grid's cells are 4 m and the
streets two cells wide, on a 3.8 km city 17 m and narrower than a cell, and the heatmap no longer
follows the streets (it did worse than uniform sampling there). Where the grid is that coarse
(:data:`MODEL_WIDTH_CELLS`) the guidance is coarse to fine: a coarse route, the 8-connected A*
path over the grid's partly free cells (:func:`~uav_planner.geometry.raster.partly_free_mask`,
which at that size still shows every street); a corridor around it; inside the corridor a seed
path, an A* over the free cell centres of a grid fine enough for the streets, pulled taut. The
samplers hand out the seed path's points first, a step apart, so the tree grows along it and
has a solution after a few hundred iterations; then they draw from the heatmap restricted to the
corridor (floored, so that the corridor keeps weight where the model sees nothing), mixed with
uniform samples, and informed by the solution's cost as usual.

References
----------
Wang et al., "Neural RRT*: Learning-based optimal path planning", IEEE T-ASE 2020.
Huang et al., "Neural Informed RRT*: Learning-based path planning with point cloud state
representations under admissible ellipsoidal constraints", ICRA 2024.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..geometry.astar import astar, dilate
from ..geometry.raster import Raster, mean_free_width, obstacle_mask, partly_free_mask
from ..geometry.workspace import Query, Workspace
from .recipes import PlanContext, Recipe, register
from .samplers import Ellipse, FreeSpace, PixelWeights, Reserve, Samples, Source, draw_points
from .smoothing import densify
from .taut import tauten

_LEVELS = 4096
"""Quantisation levels of the focal sum (pixels are ordered by level)."""

MIN_ELLIPSE_MASS = 1e-3
"""Below this share of P's mass inside the ellipse, the informed phase samples it uniformly."""


class HeatmapSampler:
    """Draws a pixel with probability ∝ P (obstacle pixels set to zero), then a uniform point in it.

    One O(pixels) set-up (the pixels in focal-sum order and their cumulative weights), then
    O(log pixels) per sample (binary search). A point that falls in the obstacle part of a pixel
    is drawn again.

    Parameters
    ----------
    ws
        The workspace.
    query
        Start and goal (the informed ellipse's foci).
    raster
        The grid P is defined on.
    heatmap
        ``(size, size)`` non-negative weights (the model's sigmoid output).
    obstacles
        The grid's :func:`~uav_planner.geometry.raster.obstacle_mask`, if already computed.
    """

    def __init__(
        self,
        ws: Workspace,
        query: Query,
        raster: Raster,
        heatmap: NDArray[np.floating],
        obstacles: NDArray[np.bool_] | None = None,
    ) -> None:
        self.query = query
        self.space = FreeSpace.of(ws)
        p = np.clip(np.asarray(heatmap, dtype=np.float64), 0.0, None)
        if p.shape != (raster.size, raster.size) or not np.isfinite(p).all():
            raise ValueError(f"heatmap must be a finite {raster.size}×{raster.size} array")
        p[obstacle_mask(ws, raster) if obstacles is None else obstacles] = 0.0
        # The pixels with weight, ordered by the focal sum |x − start| + |x − goal| of their
        # centres, quantised to _LEVELS levels (a counting sort). All of them are P; the pixels
        # that meet the ellipse of c_best are a prefix of this order.
        self._f_lo = query.straight_m
        side = raster.size * raster.cell_m
        self._f_step = 2.0 * math.sqrt(2.0) * side / (_LEVELS - 1)  # the largest focal sum fits
        # A pixel's centre may lie outside the ellipse while a corner lies inside: the focal sum
        # changes by at most 2 × half a diagonal across a pixel.
        self._f_pad = raster.cell_m * math.sqrt(2.0)
        order, self._level_end, cdf = _focal_order(
            p.ravel(),
            raster.x0,
            raster.y1,
            raster.cell_m,
            raster.size,
            query.start,
            query.goal,
            self._f_lo,
            self._f_step,
            _LEVELS,
        )
        grid = np.array([raster.x0, raster.y1, raster.cell_m, float(raster.size)])
        self.pixels = PixelWeights(cdf, order, grid)

    @property
    def total_mass(self) -> float:
        """Sum of the weights over free pixels."""
        return float(self.pixels.cdf[-1]) if len(self.pixels.cdf) else 0.0

    def sample(self, rng: np.random.Generator, n: int, c_best: float) -> Samples:
        """Draw ``n`` free points from P (``c_best`` is ignored; see :meth:`sample_in`)."""
        return draw_points(rng, self.space, n, alpha=1.0, pixels=self.pixels)

    def _prefix(self, c_best: float) -> int:
        """How many pixels, in focal order, may hold points of the ellipse of ``c_best``."""
        lv = math.floor((c_best + self._f_pad - self._f_lo) / self._f_step)
        if lv < 0:
            return 0
        return int(self._level_end[min(lv, _LEVELS - 1)])

    def ellipse_mass(self, c_best: float) -> float:
        """Share of P's mass in the pixels that meet the informed ellipse of ``c_best``."""
        k = self._prefix(c_best)
        total = self.total_mass
        return float(self.pixels.cdf[k - 1]) / total if k and total > 0 else 0.0

    def sample_in(self, rng: np.random.Generator, n: int, c_best: float) -> Samples:
        """Draw ``n`` free points from P restricted to the informed ellipse of ``c_best``.

        Nothing is recomputed when ``c_best`` improves: the restriction is a prefix of the pixels
        in focal-sum order, found by one look-up; points that fall outside the ellipse are redrawn.
        """
        return self.mixture(rng, n, c_best, 1.0)

    def mixture(self, rng: np.random.Generator, n: int, c_best: float, alpha: float) -> Samples:
        """``n`` points of ``α·P + (1 − α)·U`` over free space.

        Both are restricted to the informed ellipse of ``c_best`` when it is finite (metres).
        """
        if not math.isfinite(c_best):
            return draw_points(rng, self.space, n, alpha=alpha, pixels=self.pixels)
        return draw_points(
            rng,
            self.space,
            n,
            alpha=alpha,
            pixels=self.pixels,
            prefix=self._prefix(c_best),
            ellipse=Ellipse.informed(self.query.start, self.query.goal, c_best),
            learned=Source.NEURAL_INFORMED,
        )


@njit(cache=True)
def _focal_order(
    weights: NDArray[np.float64],
    x0: float,
    y1: float,
    cell: float,
    size: int,
    start: NDArray[np.float64],
    goal: NDArray[np.float64],
    f_lo: float,
    f_step: float,
    levels: int,
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """Pixels with weight in order of focal-sum level, the end of each level, cumulative weights."""
    n = weights.shape[0]
    level = np.empty(n, dtype=np.int64)
    count = np.zeros(levels + 1, dtype=np.int64)
    for i in range(n):
        if weights[i] <= 0.0:
            level[i] = -1
            continue
        r, c = divmod(i, size)
        x = x0 + (c + 0.5) * cell
        y = y1 - (r + 0.5) * cell
        f = math.hypot(x - start[0], y - start[1]) + math.hypot(x - goal[0], y - goal[1])
        lv = min(max(int((f - f_lo) / f_step), 0), levels - 1)
        level[i] = lv
        count[lv + 1] += 1
    for k in range(levels):
        count[k + 1] += count[k]
    level_end = count[1:].copy()
    order = np.empty(count[levels], dtype=np.int64)
    fill = count[:levels].copy()
    for i in range(n):
        lv = level[i]
        if lv >= 0:
            order[fill[lv]] = i
            fill[lv] += 1
    cdf = np.empty(order.shape[0], dtype=np.float64)
    acc = 0.0
    for j in range(order.shape[0]):
        acc += weights[order[j]]
        cdf[j] = acc
    return order, level_end, cdf


class _HeatmapMixture:
    """The heatmap sampler and the weight α of P, shared by the two neural samplers.

    Parameters
    ----------
    ws, query, raster, heatmap, obstacles
        As for :class:`HeatmapSampler`.
    alpha
        Weight of P (0 when the heatmap has no weight: the model sees nothing).
    route
        ``(k, 2)`` free points, metres, handed out in order before any drawn point (the coarse
        route of :func:`guidance`: the tree grows along it first); ``None``: none.
    """

    def __init__(
        self,
        ws: Workspace,
        query: Query,
        raster: Raster,
        heatmap: NDArray[np.floating],
        alpha: float,
        obstacles: NDArray[np.bool_] | None = None,
        route: NDArray[np.float64] | None = None,
    ) -> None:
        self.heat = HeatmapSampler(ws, query, raster, heatmap, obstacles)
        self.alpha = alpha if self.heat.total_mass > 0 else 0.0
        self._route = np.zeros((0, 2)) if route is None else np.asarray(route, dtype=np.float64)

    def _route_part(self, n: int) -> Samples | None:
        """The next ``n`` points of the route (fewer at its end), or ``None`` once it is used."""
        if not len(self._route):
            return None
        pts, self._route = self._route[:n], self._route[n:]
        return pts, np.full(len(pts), Source.NEURAL, dtype=np.int8)


class NeuralSampler(_HeatmapMixture):
    """Neural RRT*: ``x ~ α·P + (1 − α)·U(free)`` (a heatmap with no weight: uniform only).

    The distribution never changes, so points are drawn ahead (:class:`~.samplers.Reserve`).
    """

    def __init__(
        self,
        ws: Workspace,
        query: Query,
        raster: Raster,
        heatmap: NDArray[np.floating],
        alpha: float,
        obstacles: NDArray[np.bool_] | None = None,
        route: NDArray[np.float64] | None = None,
    ) -> None:
        super().__init__(ws, query, raster, heatmap, alpha, obstacles, route)
        self._reserve = Reserve(lambda rng, n: self.heat.mixture(rng, n, math.inf, self.alpha))

    def sample(self, rng: np.random.Generator, n: int, c_best: float) -> Samples:
        """Draw ``n`` points (``c_best`` is ignored)."""
        return self._route_part(n) or self._reserve.take(rng, n)


class NeuralInformedSampler(_HeatmapMixture):
    """Neural RRT*'s mixture before the first solution; the informed mixture after it.

    After a solution of cost ``c_best``: ``α·(P restricted to the ellipse) + (1 − α)·U(ellipse)``;
    when P has less than :data:`MIN_ELLIPSE_MASS` of its mass there, the ellipse uniformly.
    """

    def sample(self, rng: np.random.Generator, n: int, c_best: float) -> Samples:
        """Draw ``n`` points for the current best cost ``c_best`` (metres)."""
        route = self._route_part(n)
        if route is not None:
            return route
        alpha = self.alpha
        if math.isfinite(c_best) and self.heat.ellipse_mass(c_best) < MIN_ELLIPSE_MASS:
            alpha = 0.0
        return self.heat.mixture(rng, n, c_best, alpha)


MODEL_WIDTH_CELLS = 16.0
"""Fewest grid cells across the free space's mean width at which the heatmap guides alone.

The maps the model was trained on (the paper's generator) have 19–64; the cities of the scale set
have 21 (240 m), 12 (480 m), 6.4 (960 m), 3.4 (1.9 km) and 1.8 (3.8 km)."""

CORRIDOR_CELLS = 4.0
"""Radius of the corridor around the coarse route, grid cells (2 missed the detours of a 3.8 km
city's coarse route)."""

SEED_PASSES = 2
"""Passes of :func:`~.taut.tauten` on the seed path (on a 3.8 km city 1.0025 × the length
after 200 passes, in an eighth of the time; the smoothing after the search pulls it taut)."""

SEED_CELLS = 4.5
"""Cells of the seed path's grid across the free space's mean width (finer is slower)."""

HEAT_FLOOR = 0.05
"""Least weight of a corridor cell (the model's probabilities are in [0, 1])."""


class Guidance(NamedTuple):
    """What the neural samplers draw from (see :func:`guidance`)."""

    weights: NDArray[np.float32]
    """``(size, size)`` non-negative weights over the grid's cells."""
    leave_out: NDArray[np.bool_] | None
    """Cells given no weight (``None``: the grid's obstacle cells, computed by the sampler)."""
    route: NDArray[np.float64]
    """``(k, 2)`` points of a free path along the coarse route, metres (none: ``(0, 2)``)."""


def guidance(ctx: PlanContext) -> Guidance:
    """The weights the neural samplers draw from, the cells they leave out, a seed path.

    The model's heatmap and the grid's obstacle cells, unless the grid is coarser than the model
    knows (:data:`MODEL_WIDTH_CELLS`); then, where a seed path is found along the coarse route
    (see the module notes), the heatmap floored at :data:`HEAT_FLOOR` within
    :data:`CORRIDOR_CELLS` of the route, the cells with no free part, and the seed path. Where
    none is found (the coarse route went through a gap thinner than it can tell, as between the
    zones of a region), no weight at all: the model, out of its regime, is not trusted, and the
    samplers sample as their classical counterparts do (α = 0; on the 20 km region of the scale
    set the heatmap as it was solved 0 of 5 runs at 100 ms where uniform sampling solved 1); the
    model is then not run at all (:meth:`~.recipes.PlanContext.model_heatmap`), so its inference
    does not come out of the budget.

    Raises
    ------
    ValueError
        The context has no heatmap and no model.
    """
    ws, raster = ctx.ws, ctx.raster
    if mean_free_width(ws) >= MODEL_WIDTH_CELLS * raster.cell_m:
        return Guidance(ctx.model_heatmap(), ctx.obstacles, np.zeros((0, 2)))
    # Out of the model's regime and off any route found: no weight, so α falls to 0.
    size = (raster.size, raster.size)
    as_is = Guidance(np.zeros(size, dtype=np.float32), ctx.obstacles, np.zeros((0, 2)))
    leave_out = ~partly_free_mask(ws, raster)
    blocked = leave_out.copy()
    ends = _cells(raster, ctx.query.start), _cells(raster, ctx.query.goal)
    for r, c in ends:
        blocked[r, c] = False  # a free point's cell is partly free, however thin its part
    route = astar(blocked, ends[0], ends[1], centred=False)
    if route is None:
        return as_is
    corridor = np.zeros_like(blocked)
    corridor[route[:, 0], route[:, 1]] = True
    corridor = dilate(corridor, CORRIDOR_CELLS)
    seed = _seed_path(ctx, corridor)
    if not len(seed):
        return as_is
    weights = np.where(corridor & ~leave_out, np.maximum(ctx.model_heatmap(), HEAT_FLOOR), 0.0)
    return Guidance(weights.astype(np.float32), leave_out, seed)


def _seed_path(ctx: PlanContext, corridor: NDArray[np.bool_]) -> NDArray[np.float64]:
    """A free path within ``corridor`` (cells of the grid), pulled taut, as points a step apart.

    An A* over the cells of a finer grid (:data:`SEED_CELLS` across the mean free width) whose
    centres are free, inside the corridor; consecutive free centres of such a grid see each other
    but where a corner pokes between them (see :func:`_bridged`). The start is left out. Empty
    when that search finds no path.
    """
    ws, query, raster = ctx.ws, ctx.query, ctx.raster
    k = max(1, math.ceil(SEED_CELLS * raster.cell_m / mean_free_width(ws)))
    grid = Raster(raster.x0, raster.y1, raster.cell_m / k, raster.size * k)
    cells = np.argwhere(np.repeat(np.repeat(corridor, k, axis=0), k, axis=1))
    blocked = np.ones((grid.size, grid.size), dtype=np.bool_)
    free = cells[ws.points_free(grid.to_world(cells + 0.5))]
    blocked[free[:, 0], free[:, 1]] = False
    ends = _cells(grid, query.start), _cells(grid, query.goal)
    for r, c in ends:
        blocked[r, c] = False
    path = astar(blocked, ends[0], ends[1], centred=False)
    if path is None:
        return np.zeros((0, 2))
    pts = grid.to_world(path + 0.5)
    pts[0], pts[-1] = query.start, query.goal
    pts = _bridged(ws, pts, grid.cell_m)
    if len(pts) < 2:
        return np.zeros((0, 2))
    return densify(tauten(ws, pts, SEED_PASSES), 0.9 * ctx.step_m)[1:]


_NUDGES = np.array(
    sorted(
        ((dx, dy) for dx in np.linspace(-0.5, 0.5, 5) for dy in np.linspace(-0.5, 0.5, 5)),
        key=lambda d: d[0] ** 2 + d[1] ** 2,
    )
)
"""Offsets from a leg's midpoint, cells, tried for a point that bridges it, nearest first."""


def _bridged(ws: Workspace, pts: NDArray[np.float64], cell_m: float) -> NDArray[np.float64]:
    """``pts`` with a point put into each leg that is not free, where one bridges it.

    A leg between two free cell centres is blocked only by a corner poking between them; a
    point near its midpoint (:data:`_NUDGES`) usually sees both ends. The path is cut before the
    first leg that no such point bridges.
    """
    blind = np.flatnonzero(~ws.segments_free(pts[:-1], pts[1:]))
    out = list(pts)
    for i in blind[::-1]:  # from the end, so that the indices before stay valid
        a, b = pts[i], pts[i + 1]
        mids = (a + b) / 2 + cell_m * _NUDGES
        ends_a, ends_b = np.repeat(a[None], len(mids), 0), np.repeat(b[None], len(mids), 0)
        sees = ws.segments_free(ends_a, mids) & ws.segments_free(mids, ends_b)
        if sees.any():
            out.insert(i + 1, mids[sees.argmax()])
        else:
            del out[i + 1 :]
    return np.array(out).reshape(-1, 2)


def _cells(grid: Raster, p: NDArray[np.float64]) -> tuple[int, int]:
    """The ``(row, col)`` cell of ``grid`` that point ``p`` (metres) lies in, clipped to it."""
    r, c = np.clip(np.floor(grid.to_pixel(p)).astype(np.int64), 0, grid.size - 1)
    return int(r), int(c)


def _neural(ctx: PlanContext) -> NeuralSampler:
    g = guidance(ctx)
    return NeuralSampler(ctx.ws, ctx.query, ctx.raster, g.weights, ctx.alpha, g.leave_out, g.route)


def _neural_informed(ctx: PlanContext) -> NeuralInformedSampler:
    g = guidance(ctx)
    return NeuralInformedSampler(
        ctx.ws, ctx.query, ctx.raster, g.weights, ctx.alpha, g.leave_out, g.route
    )


register(Recipe("neural-rrt-star", "Neural RRT*: α·P + (1 − α)·U(free)", _neural, needs_model=True))
register(
    Recipe(
        "neural-informed-rrt-star",
        "Neural Informed RRT*: α·P + (1 − α)·U, then P and U restricted to the informed ellipse",
        _neural_informed,
        needs_model=True,
    )
)
