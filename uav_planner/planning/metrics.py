"""Path metrics: length, smoothness (two definitions), success."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..geometry.workspace import Query, Workspace


def path_length(path: ArrayLike) -> float:
    """Sum of leg lengths of ``(N, 2)`` points, metres (``inf`` for an empty path)."""
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(p) == 0:
        return math.inf
    return float(np.hypot(*np.diff(p, axis=0).T).sum())


def _legs(path: ArrayLike) -> np.ndarray:
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    d = np.diff(p, axis=0)
    return d[np.hypot(d[:, 0], d[:, 1]) > 1e-12]  # repeated points turn nothing


def smoothness_rad(path: ArrayLike) -> float:
    """Sum of absolute turning angles at the interior vertices, radians (0 for a straight line)."""
    d = _legs(path)
    if len(d) < 2:
        return 0.0
    heading = np.arctan2(d[:, 1], d[:, 0])
    turn = np.angle(np.exp(1j * np.diff(heading)))
    return float(np.abs(turn).sum())


def ompl_smoothness(path: ArrayLike) -> float:
    """OMPL's ``PathGeometric::smoothness``: Σ (2θ / (a + b))² over consecutive leg pairs, 1/m².

    θ is the turning angle between legs of lengths a and b.
    """
    d = _legs(path)
    if len(d) < 2:
        return 0.0
    a = np.hypot(d[:-1, 0], d[:-1, 1])
    b = np.hypot(d[1:, 0], d[1:, 1])
    cos = np.clip((d[:-1] * d[1:]).sum(1) / (a * b), -1.0, 1.0)
    theta = np.arccos(cos)
    return float(((2 * theta / (a + b)) ** 2).sum())


@dataclass(frozen=True)
class PathMetrics:
    """The paper's scores for one path.

    Attributes
    ----------
    success
        Collision-free (independent check) and reaching the goal within the tolerance.
    length_m
        Path length, metres.
    smoothness_rad
        Sum of absolute turning angles, radians.
    ompl_smoothness
        OMPL's smoothness, 1/m².
    """

    success: bool
    length_m: float
    smoothness_rad: float
    ompl_smoothness: float


def score(
    ws: Workspace, query: Query, path: ArrayLike, goal_tolerance_m: float = 1e-6
) -> PathMetrics:
    """Score ``path`` (metres) for ``query`` on ``ws``; success uses the shapely-based validator."""
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    ok = (
        len(p) >= 2
        and float(np.hypot(*(p[0] - query.start))) <= goal_tolerance_m
        and float(np.hypot(*(p[-1] - query.goal))) <= goal_tolerance_m
        and not ws.path_violations(p)
    )
    return PathMetrics(bool(ok), path_length(p), smoothness_rad(p), ompl_smoothness(p))
