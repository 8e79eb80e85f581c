"""Samplers: where the RRT* engine tries to grow next.

Every sampler draws a batch of points in free space given the current best cost ``c_best``
(``inf`` before the first solution) and tags each point with its source, so that a recording can
colour samples by where they came from. The engine asks for batches; it never samples by itself.

References
----------
Gammell, Srinivasa, Barfoot, "Informed RRT*: Optimal sampling-based path planning focused via
direct sampling of an admissible ellipsoidal heuristic", IROS 2014.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ..geometry.workspace import Workspace


class Source(IntEnum):
    """Where a sample came from."""

    UNIFORM = 0
    INFORMED = 1
    NEURAL = 2
    NEURAL_INFORMED = 3


Samples = tuple[NDArray[np.float64], NDArray[np.int8]]
"""``(points (n, 2) metres, sources (n,) Source codes)``."""


class Sampler(Protocol):
    """Draws points in free space."""

    def sample(self, rng: np.random.Generator, n: int, c_best: float) -> Samples:
        """Draw up to ``n`` free points (fewer if a region has almost no free space).

        Parameters
        ----------
        rng
            The run's random generator.
        n
            How many points.
        c_best
            Current best path cost, metres (``inf`` before the first solution).
        """
        ...


@dataclass(frozen=True)
class Ellipse:
    """The informed set ``{x : |x − start| + |x − goal| ≤ c_best}`` (metres, radians).

    Attributes
    ----------
    center
        ``(2,)`` midpoint of start and goal.
    a, b
        Semi-major and semi-minor axes, metres.
    angle
        Direction of the major axis, radians from +x.
    """

    center: NDArray[np.float64]
    a: float
    b: float
    angle: float

    @classmethod
    def informed(
        cls, start: NDArray[np.float64], goal: NDArray[np.float64], c_best: float
    ) -> Ellipse:
        """The prolate ellipse with foci ``start`` and ``goal`` and transverse diameter ``c_best``."""
        c_min = float(np.hypot(*(goal - start)))
        c = max(c_best, c_min)
        return cls(
            center=(start + goal) / 2,
            a=c / 2,
            b=math.sqrt(max(c * c - c_min * c_min, 0.0)) / 2,
            angle=math.atan2(goal[1] - start[1], goal[0] - start[0]),
        )

    def to_unit(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """Coordinates of ``(n, 2)`` points in the frame where the ellipse is the unit disc."""
        d = p - self.center
        ca, sa = math.cos(self.angle), math.sin(self.angle)
        u = (d[:, 0] * ca + d[:, 1] * sa) / self.a
        v = (-d[:, 0] * sa + d[:, 1] * ca) / max(self.b, 1e-12)
        return np.stack([u, v], axis=1)

    def contains(self, p: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether each of ``(n, 2)`` points lies in the closed ellipse."""
        q = self.to_unit(p)
        return np.asarray(q[:, 0] ** 2 + q[:, 1] ** 2 <= 1.0)

    def from_unit_disc(self, rng: np.random.Generator, n: int) -> NDArray[np.float64]:
        """``n`` points uniform in the ellipse (uniform in the unit disc, then scaled and rotated)."""
        r = np.sqrt(rng.random(n))
        t = rng.random(n) * 2 * math.pi
        u, v = r * np.cos(t) * self.a, r * np.sin(t) * self.b
        ca, sa = math.cos(self.angle), math.sin(self.angle)
        return np.stack([self.center[0] + u * ca - v * sa, self.center[1] + u * sa + v * ca], 1)

    @property
    def area(self) -> float:
        """Area, square metres."""
        return math.pi * self.a * self.b


def draw_until(
    n: int,
    draw: Callable[[int], NDArray[np.float64]],
    keep: Callable[[NDArray[np.float64]], NDArray[np.bool_]],
    tries: int,
) -> NDArray[np.float64]:
    """Rejection sampling: ``draw(m)`` candidates and ``keep`` the accepted ones until ``n``
    points are accepted or ``tries`` draws are spent; ``draw`` is asked for what is still missing
    (it may ask for more). Returns at most ``n`` points, fewer if the tries ran out."""
    out: list[NDArray[np.float64]] = []
    got = 0
    for _ in range(tries):
        p = draw(n - got)
        p = p[keep(p)]
        out.append(p)
        got += len(p)
        if got >= n:
            break
    return np.concatenate(out)[:n] if out else np.zeros((0, 2))


class UniformSampler:
    """Uniform over the free space, by rejection from its bounding box."""

    def __init__(self, ws: Workspace) -> None:
        self.ws = ws
        xmin, ymin, xmax, ymax = ws.bounds
        self._lo = np.array([xmin, ymin])
        self._span = np.array([xmax - xmin, ymax - ymin])
        self._accept = max(ws.free.area / float(np.prod(self._span)), 1e-3)

    def sample(self, rng: np.random.Generator, n: int, c_best: float) -> Samples:
        """Draw ``n`` points uniform in free space (``c_best`` is ignored)."""

        def draw(missing: int) -> NDArray[np.float64]:
            m = int(missing / self._accept * 1.2) + 8  # enough, at the expected acceptance
            return self._lo + rng.random((m, 2)) * self._span

        pts = draw_until(n, draw, self.ws.points_free, tries=50)
        return pts, np.full(len(pts), Source.UNIFORM, dtype=np.int8)


class InformedSampler:
    """Uniform over free space ∩ the informed ellipse once a solution exists, else ``before``.

    Parameters
    ----------
    ws
        The workspace (its start and goal are the ellipse's foci).
    before
        Sampler used while ``c_best`` is infinite (uniform by default).
    """

    def __init__(self, ws: Workspace, before: Sampler | None = None) -> None:
        self.ws = ws
        self.before = before or UniformSampler(ws)
        self._fallback = UniformSampler(ws)

    def sample(self, rng: np.random.Generator, n: int, c_best: float) -> Samples:
        """Draw ``n`` points; uniform in the ellipse of ``c_best`` once it is finite."""
        if not math.isfinite(c_best):
            return self.before.sample(rng, n, c_best)
        e = Ellipse.informed(self.ws.start, self.ws.goal, c_best)
        pts = draw_until(n, lambda m: e.from_unit_disc(rng, 2 * m + 8), self.ws.points_free, 20)
        if len(pts) < n:  # the ellipse is almost all obstacle: fill up from the whole space
            extra, _ = self._fallback.sample(rng, n - len(pts), c_best)
            pts = np.concatenate([pts, extra])
        return pts, np.full(len(pts), Source.INFORMED, dtype=np.int8)


class MixtureSampler:
    """Each point from component ``k`` with probability ``weights[k]``.

    Parameters
    ----------
    components
        ``(weight, sampler)`` pairs; weights are normalised; zero-weight components are skipped.
    """

    def __init__(self, components: list[tuple[float, Sampler]]) -> None:
        w = np.array([c[0] for c in components], dtype=np.float64)
        if len(w) == 0 or np.any(w < 0) or w.sum() <= 0:
            raise ValueError("mixture weights must be ≥ 0 and not all zero")
        self.weights = w / w.sum()
        self.samplers = [c[1] for c in components]

    def sample(self, rng: np.random.Generator, n: int, c_best: float) -> Samples:
        """Draw ``n`` points, split among the components by a multinomial draw, in random order."""
        counts = rng.multinomial(n, self.weights)
        parts = [
            s.sample(rng, int(k), c_best) for k, s in zip(counts, self.samplers, strict=True) if k
        ]
        pts = np.concatenate([p[0] for p in parts])
        src = np.concatenate([p[1] for p in parts])
        order = rng.permutation(len(pts))
        return pts[order], src[order]
