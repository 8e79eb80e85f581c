"""Neural RRT* and Neural Informed RRT*: the U-Net's heatmap as a sampling distribution.

``neural-rrt-star`` samples ``x ~ α·P + (1 − α)·U(free)`` (the paper's eq. 1).
``neural-informed-rrt-star`` does the same until a path of cost ``c_best`` exists, then samples
``x ~ α·(P restricted to the informed ellipse, renormalised) + (1 − α)·U(ellipse)``; when P has
almost no mass left in the ellipse it samples the ellipse uniformly. Both are recipes over the
one RRT* engine.

References
----------
Wang et al., "Neural RRT*: Learning-based optimal path planning", IEEE T-ASE 2020.
Huang et al., "Neural Informed RRT*: Learning-based path planning with point cloud state
representations under admissible ellipsoidal constraints", ICRA 2024.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..geometry.raster import Raster, obstacle_mask
from ..geometry.workspace import Query, Workspace
from .recipes import PlanContext, Recipe, register
from .samplers import Ellipse, FreeSpace, PixelWeights, Reserve, Samples, Source, draw_points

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
    """

    def __init__(
        self,
        ws: Workspace,
        query: Query,
        raster: Raster,
        heatmap: NDArray[np.floating],
        alpha: float,
        obstacles: NDArray[np.bool_] | None = None,
    ) -> None:
        self.heat = HeatmapSampler(ws, query, raster, heatmap, obstacles)
        self.alpha = alpha if self.heat.total_mass > 0 else 0.0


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
    ) -> None:
        super().__init__(ws, query, raster, heatmap, alpha, obstacles)
        self._reserve = Reserve(lambda rng, n: self.heat.mixture(rng, n, math.inf, self.alpha))

    def sample(self, rng: np.random.Generator, n: int, c_best: float) -> Samples:
        """Draw ``n`` points (``c_best`` is ignored)."""
        return self._reserve.take(rng, n)


class NeuralInformedSampler(_HeatmapMixture):
    """Neural RRT*'s mixture before the first solution; the informed mixture after it.

    After a solution of cost ``c_best``: ``α·(P restricted to the ellipse) + (1 − α)·U(ellipse)``;
    when P has less than :data:`MIN_ELLIPSE_MASS` of its mass there, the ellipse uniformly.
    """

    def sample(self, rng: np.random.Generator, n: int, c_best: float) -> Samples:
        """Draw ``n`` points for the current best cost ``c_best`` (metres)."""
        alpha = self.alpha
        if math.isfinite(c_best) and self.heat.ellipse_mass(c_best) < MIN_ELLIPSE_MASS:
            alpha = 0.0
        return self.heat.mixture(rng, n, c_best, alpha)


def _heatmap(ctx: PlanContext) -> NDArray[np.float32]:
    if ctx.heatmap is None:
        raise ValueError("this planner needs the model's heatmap")
    return ctx.heatmap


def _neural(ctx: PlanContext) -> NeuralSampler:
    return NeuralSampler(ctx.ws, ctx.query, ctx.raster, _heatmap(ctx), ctx.alpha, ctx.obstacles)


def _neural_informed(ctx: PlanContext) -> NeuralInformedSampler:
    return NeuralInformedSampler(
        ctx.ws, ctx.query, ctx.raster, _heatmap(ctx), ctx.alpha, ctx.obstacles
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
