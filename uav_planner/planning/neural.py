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
from ..geometry.workspace import Workspace
from .planners import PlanContext, Recipe, register
from .samplers import (
    Ellipse,
    InformedSampler,
    MixtureSampler,
    Sampler,
    Samples,
    Source,
    UniformSampler,
    draw_until,
)

_LEVELS = 4096
"""Quantisation levels of the focal sum (pixels are ordered by level)."""

MIN_ELLIPSE_MASS = 1e-3
"""Below this share of P's mass inside the ellipse, the informed phase samples it uniformly."""


class HeatmapSampler:
    """Draws a pixel with probability ∝ P (obstacle pixels set to zero), then a uniform point in it.

    One O(pixels) set-up (cumulative sums), then O(log pixels) per sample (searchsorted). A
    point that falls in the obstacle part of a pixel is drawn again.

    Parameters
    ----------
    ws
        The workspace.
    raster
        The grid P is defined on.
    heatmap
        ``(size, size)`` non-negative weights (the model's sigmoid output).
    obstacles
        The grid's :func:`~uav_planner.geometry.raster.obstacle_mask`, if already computed.
    source
        Tag of the samples.
    """

    def __init__(
        self,
        ws: Workspace,
        raster: Raster,
        heatmap: NDArray[np.floating],
        obstacles: NDArray[np.bool_] | None = None,
        source: Source = Source.NEURAL,
    ) -> None:
        self.ws = ws
        self.raster = raster
        p = np.clip(np.asarray(heatmap, dtype=np.float64), 0.0, None)
        if p.shape != (raster.size, raster.size) or not np.isfinite(p).all():
            raise ValueError(f"heatmap must be a finite {raster.size}×{raster.size} array")
        p[obstacle_mask(ws, raster) if obstacles is None else obstacles] = 0.0
        self.weights = p.ravel()
        self.source = source
        self._cdf = np.cumsum(self.weights)
        # For the informed restriction: the pixels with weight, ordered by the focal sum
        # |x − start| + |x − goal| of their centres, quantised to _LEVELS levels (a counting
        # sort). The pixels that meet the ellipse of c_best are then a prefix of this order.
        self._f_lo = float(np.hypot(*(ws.goal - ws.start)))
        side = raster.size * raster.cell_m
        self._f_step = 2.0 * math.sqrt(2.0) * side / (_LEVELS - 1)  # the largest focal sum fits
        # A pixel's centre may lie outside the ellipse while a corner lies inside: the focal sum
        # changes by at most 2 × half a diagonal across a pixel.
        self._f_pad = raster.cell_m * math.sqrt(2.0)
        self._by_focal, self._level_end, self._focal_cdf = _focal_order(
            self.weights,
            raster.x0,
            raster.y1,
            raster.cell_m,
            raster.size,
            ws.start,
            ws.goal,
            self._f_lo,
            self._f_step,
            _LEVELS,
        )

    @property
    def total_mass(self) -> float:
        """Sum of the weights over free pixels."""
        return float(self._cdf[-1]) if len(self._cdf) else 0.0

    def _draw(
        self,
        rng: np.random.Generator,
        n: int,
        cdf: NDArray[np.float64],
        index: NDArray[np.int64] | None,
    ) -> NDArray[np.float64]:
        k = np.searchsorted(cdf, rng.random(n) * cdf[-1], side="right")
        k = np.minimum(k, len(cdf) - 1)
        pix = k if index is None else index[k]
        r, c = np.divmod(pix, self.raster.size)
        return self.raster.to_world(np.stack([r + rng.random(n), c + rng.random(n)], 1))

    def sample(self, rng: np.random.Generator, n: int, c_best: float) -> Samples:
        """Draw ``n`` free points from P (``c_best`` is ignored; see :meth:`sample_in`)."""
        return self._sample(rng, n, self._cdf, None, None)

    def _prefix(self, c_best: float) -> int:
        """How many pixels, in focal order, may hold points of the ellipse of ``c_best``."""
        lv = math.floor((c_best + self._f_pad - self._f_lo) / self._f_step)
        if lv < 0:
            return 0
        return int(self._level_end[min(lv, _LEVELS - 1)])

    def ellipse_mass(self, c_best: float) -> float:
        """Share of P's mass in the pixels that meet the informed ellipse of ``c_best``."""
        k = self._prefix(c_best)
        return float(self._focal_cdf[k - 1]) / self.total_mass if k and self.total_mass > 0 else 0.0

    def sample_in(self, rng: np.random.Generator, n: int, c_best: float) -> Samples:
        """Draw ``n`` free points from P restricted to the informed ellipse of ``c_best``.

        Nothing is recomputed when ``c_best`` improves: the restriction is a prefix of the pixels
        in focal-sum order, found by one look-up; points that fall outside the ellipse are redrawn.
        """
        k = self._prefix(c_best)
        e = Ellipse.informed(self.ws.start, self.ws.goal, c_best)
        return self._sample(rng, n, self._focal_cdf[:k], self._by_focal[:k], e)

    def _sample(
        self,
        rng: np.random.Generator,
        n: int,
        cdf: NDArray[np.float64],
        index: NDArray[np.int64] | None,
        ellipse: Ellipse | None,
    ) -> Samples:
        def keep(p: NDArray[np.float64]) -> NDArray[np.bool_]:
            ok = self.ws.points_free(p)
            return ok & ellipse.contains(p) if ellipse is not None else ok

        pts = draw_until(n, lambda m: self._draw(rng, m + 4, cdf, index), keep, tries=20)
        return pts, np.full(len(pts), self.source, dtype=np.int8)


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


class _EllipseHeatmap:
    """P restricted to the current informed ellipse (a sampler view of :class:`HeatmapSampler`)."""

    def __init__(self, heat: HeatmapSampler) -> None:
        self.heat = heat

    def sample(self, rng: np.random.Generator, n: int, c_best: float) -> Samples:
        pts, _ = self.heat.sample_in(rng, n, c_best)
        return pts, np.full(len(pts), Source.NEURAL_INFORMED, dtype=np.int8)


class NeuralInformedSampler:
    """Neural RRT*'s mixture before the first solution; the informed mixture after it.

    Parameters
    ----------
    ws, raster, heatmap
        As for :class:`HeatmapSampler`.
    alpha
        Weight of P in both phases.
    """

    def __init__(
        self,
        ws: Workspace,
        raster: Raster,
        heatmap: NDArray[np.floating],
        alpha: float,
        obstacles: NDArray[np.bool_] | None = None,
    ) -> None:
        self.heat = HeatmapSampler(ws, raster, heatmap, obstacles)
        self.alpha = alpha
        uniform = UniformSampler(ws)
        self.before = _mixture(alpha, self.heat, uniform)
        self.informed = InformedSampler(ws)
        self.after = _mixture(alpha, _EllipseHeatmap(self.heat), self.informed)

    def sample(self, rng: np.random.Generator, n: int, c_best: float) -> Samples:
        """Draw ``n`` points for the current best cost ``c_best`` (metres)."""
        if not math.isfinite(c_best):
            return self.before.sample(rng, n, c_best)
        if self.heat.ellipse_mass(c_best) < MIN_ELLIPSE_MASS:
            return self.informed.sample(rng, n, c_best)
        return self.after.sample(rng, n, c_best)


def _mixture(alpha: float, learned: Sampler, uniform: Sampler) -> MixtureSampler:
    parts = [(alpha, learned), (1.0 - alpha, uniform)]
    return MixtureSampler([(w, s) for w, s in parts if w > 0])


def _heatmap(ctx: PlanContext) -> NDArray[np.float32]:
    if ctx.heatmap is None:
        raise ValueError("this planner needs the model's heatmap")
    return ctx.heatmap


def _neural(ctx: PlanContext) -> MixtureSampler | HeatmapSampler:
    heat = HeatmapSampler(ctx.ws, ctx.raster, _heatmap(ctx), ctx.obstacles)
    if heat.total_mass <= 0:  # the model sees nothing: behave as RRT*
        return _mixture(0.0, heat, UniformSampler(ctx.ws))
    return _mixture(ctx.alpha, heat, UniformSampler(ctx.ws))


def _neural_informed(ctx: PlanContext) -> NeuralInformedSampler:
    heatmap = _heatmap(ctx)
    alpha = ctx.alpha if float(np.clip(heatmap, 0, None).sum()) > 0 else 0.0
    return NeuralInformedSampler(ctx.ws, ctx.raster, heatmap, alpha, ctx.obstacles)


register(Recipe("neural-rrt-star", "Neural RRT*: α·P + (1 − α)·U(free)", _neural, needs_model=True))
register(
    Recipe(
        "neural-informed-rrt-star",
        "Neural Informed RRT*: α·P + (1 − α)·U, then P and U restricted to the informed ellipse",
        _neural_informed,
        needs_model=True,
    )
)
