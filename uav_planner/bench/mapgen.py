"""Seeded generator of local-frame maps: sparse, medium and dense fields of no-fly polygons.

The polygons are convex and concave, inside a square fence, with a far-apart start and goal that
do not see each other.

The benchmark maps (``missions/bench``) and the U-Net's training maps come from this one generator,
from disjoint seed ranges (:data:`BENCH_SEED_BASE`, :data:`TRAIN_SEED_BASE`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import shapely
from numpy.typing import ArrayLike
from shapely import affinity
from shapely.geometry import LineString, Point, Polygon

from ..geometry.workspace import Workspace
from ..mission import DEFAULT_ALTITUDE_M

MAP_SIZE_M = 224.0
"""Side of a generated map, metres (one U-Net cell per metre)."""

DENSITIES: dict[str, tuple[int, int]] = {"sparse": (5, 8), "medium": (12, 16), "dense": (24, 30)}
"""Obstacle count range per density."""

BENCH_SEED_BASE = 1_000_000
"""Seeds of benchmark maps are ``BENCH_SEED_BASE + k``; training never uses them."""

TRAIN_SEED_BASE = 0
"""Training maps use seeds from here up to, never reaching, :data:`BENCH_SEED_BASE`."""

MIN_START_GOAL_M = 0.6 * MAP_SIZE_M
"""Minimum straight-line distance from start to goal, metres."""


def _convex(rng: np.random.Generator, r: float) -> Polygon:
    n = int(rng.integers(5, 10))
    ang = rng.uniform(0, 2 * math.pi, n)
    rad = r * np.sqrt(rng.uniform(0.3, 1.0, n))
    hull = shapely.MultiPoint(np.c_[rad * np.cos(ang), rad * np.sin(ang)]).convex_hull
    return hull if isinstance(hull, Polygon) else Point(0, 0).buffer(r / 2, quad_segs=2)


def _rectangle(rng: np.random.Generator, r: float) -> Polygon:
    w, h = r * rng.uniform(0.5, 1.2), r * rng.uniform(0.3, 1.0)
    return shapely.box(-w, -h, w, h)


def _l_shape(rng: np.random.Generator, r: float) -> Polygon:
    a, t = r * rng.uniform(0.9, 1.4), r * rng.uniform(0.25, 0.45)
    return Polygon([(-a, -a), (a, -a), (a, -a + t), (-a + t, -a + t), (-a + t, a), (-a, a)])


def _u_shape(rng: np.random.Generator, r: float) -> Polygon:
    a, t = r * rng.uniform(0.9, 1.3), r * rng.uniform(0.25, 0.4)
    return Polygon(
        [
            (-a, -a),
            (a, -a),
            (a, a),
            (a - t, a),
            (a - t, -a + t),
            (-a + t, -a + t),
            (-a + t, a),
            (-a, a),
        ]
    )


def _star(rng: np.random.Generator, r: float) -> Polygon:
    n = int(rng.integers(5, 8))
    ang = np.linspace(0, 2 * math.pi, 2 * n, endpoint=False)
    rad = np.where(np.arange(2 * n) % 2 == 0, r, r * rng.uniform(0.35, 0.6))
    return Polygon(np.c_[rad * np.cos(ang), rad * np.sin(ang)])


_SHAPES = (_convex, _rectangle, _l_shape, _u_shape, _star)
"""Convex shapes first (convex hull, rectangle), then concave ones (L, U, star)."""


def random_obstacles(
    rng: np.random.Generator, density: str, size: float = MAP_SIZE_M
) -> list[Polygon]:
    """Random no-fly polygons for one map of side ``size`` metres; about half are concave."""
    lo, hi = DENSITIES[density]
    out: list[Polygon] = []
    for _ in range(int(rng.integers(lo, hi + 1))):
        shape = _SHAPES[int(rng.integers(len(_SHAPES)))](rng, size * rng.uniform(0.045, 0.095))
        shape = affinity.rotate(shape, float(rng.uniform(0, 360)), origin=(0, 0))
        x, y = rng.uniform(0.08 * size, 0.92 * size, 2)
        out.append(affinity.translate(shape, float(x), float(y)))
    return out


def pick_start_goal(
    rng: np.random.Generator,
    ws_free: Any,
    size: float = MAP_SIZE_M,
    *,
    margin: float = 4.0,
    tries: int = 400,
) -> tuple[np.ndarray, np.ndarray] | None:
    """A start and goal in one free component, ≥ :data:`MIN_START_GOAL_M` apart; ``None`` if none.

    Both are ``margin`` metres from every obstacle and not in sight of each other.
    """
    inner = ws_free.buffer(-margin)
    if inner.is_empty:
        return None
    for _ in range(tries):
        a, b = rng.uniform(0.03 * size, 0.97 * size, (2, 2))
        if np.hypot(*(a - b)) < MIN_START_GOAL_M:
            continue
        if not (inner.contains(Point(a)) and inner.contains(Point(b))):
            continue
        if ws_free.covers(LineString([a, b])):
            continue
        part = next(g for g in getattr(ws_free, "geoms", [ws_free]) if g.covers(Point(a)))
        if part.covers(Point(b)):
            return a, b
    return None


def generate_map(seed: int, density: str, name: str | None = None) -> dict[str, Any]:
    """One local-frame map (the local-map JSON schema plus ``category`` and ``seed``).

    Retries with derived seeds until the start and goal are placeable and connected.
    """
    if density not in DENSITIES:
        raise ValueError(f"density must be one of {sorted(DENSITIES)}, not {density!r}")
    fence = shapely.box(0, 0, MAP_SIZE_M, MAP_SIZE_M)
    for attempt in range(100):
        rng = np.random.default_rng([seed, attempt])
        zones = [z for z in random_obstacles(rng, density) if z.is_valid and z.area > 1.0]
        free = fence.difference(shapely.union_all(zones))
        pair = pick_start_goal(rng, free)
        if pair is None:
            continue
        start, goal = pair
        # The same checks as any mission: free space left, start and goal in it.
        Workspace.from_local(fence, zones).query(start, goal)
        return map_doc(
            name or f"{density}_{seed}", density, seed, fence, zones, start, goal, clearance_m=0.0
        )
    raise RuntimeError(f"no valid map for seed {seed} ({density}) after 100 attempts")


def map_doc(
    name: str,
    category: str,
    seed: int,
    fence: Polygon,
    zones: list[Polygon],
    start: ArrayLike,
    goal: ArrayLike,
    *,
    clearance_m: float,
) -> dict[str, Any]:
    """A generated map as a local-map document (coordinates in metres, rounded to 1 mm).

    The local-map JSON schema plus ``category`` and ``seed``; exterior rings only.
    """

    def ring(poly: Polygon) -> list[list[float]]:
        return [[round(float(x), 3), round(float(y), 3)] for x, y in poly.exterior.coords[:-1]]

    return {
        "name": name,
        "frame": "local",
        "category": category,
        "seed": seed,
        "fence": ring(fence),
        "no_fly": [ring(z) for z in zones],
        "start": [round(float(v), 3) for v in np.asarray(start)],
        "goal": [round(float(v), 3) for v in np.asarray(goal)],
        "altitude_m": DEFAULT_ALTITUDE_M,
        "clearance_m": clearance_m,
    }


def bench_maps() -> list[dict[str, Any]]:
    """The 15 benchmark maps of the paper's protocol: 5 sparse, 5 medium, 5 dense."""
    return [
        generate_map(BENCH_SEED_BASE + 100 * d + k, density, name=f"{density}_{k + 1}")
        for d, density in enumerate(DENSITIES)
        for k in range(5)
    ]
