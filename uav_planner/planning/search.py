"""What a search is asked and what it returns: its limits, options, tree, result and observer.

The value types of the one RRT* loop (:mod:`.engine`) and of the exact planner
(:mod:`.shortest`), apart from the loop itself so that a recipe, a recorder or a front end can
use them without the JIT-compiled kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import OptionsError
from ..geometry.workspace import Query, Workspace


class Status(Enum):
    """How a search ended."""

    SUCCESS = "success"
    """A path to the goal was found (:attr:`SearchResult.success`)."""
    NO_PATH = "no path within the budget"
    INVALID_START_GOAL = "invalid start or goal"
    BUDGET_SPENT = "the time budget was spent before the search began"


@dataclass(frozen=True)
class Termination:
    """When to stop: whichever limit comes first.

    Attributes
    ----------
    iterations
        Samples to draw (each is one iteration, failed extensions included).
    time_s
        Wall-clock budget, seconds (``None``: no limit).
    first_solution
        Stop as soon as the goal is reached.
    """

    iterations: int = 1000
    time_s: float | None = None
    first_solution: bool = False

    def __post_init__(self) -> None:
        if self.iterations < 1:
            raise OptionsError(f"iterations must be ≥ 1, got {self.iterations}")
        if self.time_s is not None and not (math.isfinite(self.time_s) and self.time_s > 0):
            raise OptionsError(f"time budget must be a finite > 0 s, got {self.time_s}")


@dataclass(frozen=True)
class EngineOptions:
    """RRT* parameters (the paper's defaults: step 10, rewiring radius 10).

    Attributes
    ----------
    step_m
        Steering step δ, metres.
    rewire_radius_m
        Neighbourhood radius r, metres, or ``"auto"``: Karaman–Frazzoli's
        ``γ·(log n / n)^½`` with ``γ = 2·(1.5·area/π)^½``, capped at the step.
    goal_tolerance_m
        A new node this close to the goal connects to it if the segment is free (default: step).
    batch
        Samples asked of the sampler at once.
    steer_candidates
        Nodes tried, nearest first, to steer from: when the motion from the nearest node towards
        a sample is blocked, the next nearest is tried, up to this many (1: textbook RRT*, which
        drops the sample). Samples then still grow the tree where a thin wall puts the nearest
        node on its far side; the rest of the iteration (parent choice, rewiring) is unchanged.
    refresh_fraction
        A batch is cut short, so that the sampler sees the new best cost, at the first solution
        and whenever the best cost has fallen by more than this fraction since the sampler last
        saw it. A sampler never sees a cost below the true one, so an informed set drawn from is
        always a superset of the current one (admissible); 0 refreshes on every improvement.
    """

    step_m: float = 10.0
    rewire_radius_m: float | Literal["auto"] = 10.0
    goal_tolerance_m: float | None = None
    batch: int = 32
    steer_candidates: int = 8
    refresh_fraction: float = 0.01

    def __post_init__(self) -> None:
        if not (math.isfinite(self.step_m) and self.step_m > 0):
            raise OptionsError(f"step must be a finite > 0 m, got {self.step_m}")
        r = self.rewire_radius_m
        if r != "auto" and not (isinstance(r, int | float) and math.isfinite(r) and r > 0):
            raise OptionsError(f"rewiring radius must be a finite > 0 m or 'auto', got {r!r}")
        g = self.goal_tolerance_m
        if g is not None and not (math.isfinite(g) and g > 0):
            raise OptionsError(f"goal tolerance must be a finite > 0 m, got {g}")
        if self.batch < 1:
            raise OptionsError("batch must be ≥ 1")
        if self.steer_candidates < 1:
            raise OptionsError(f"steer candidates must be ≥ 1, got {self.steer_candidates}")
        if not 0.0 <= self.refresh_fraction < 1.0:
            raise OptionsError(f"refresh fraction must be in [0, 1), got {self.refresh_fraction}")


@dataclass(frozen=True)
class Tree:
    """The search tree (index 0 is the start).

    Attributes
    ----------
    nodes
        ``(n, 2)`` positions, metres.
    parents
        ``(n,)`` parent index, -1 for the root.
    costs
        ``(n,)`` cost-to-come along the tree, metres.
    iteration
        ``(n,)`` iteration at which each node was added (-1 for the root).
    """

    nodes: NDArray[np.float64]
    parents: NDArray[np.int64]
    costs: NDArray[np.float64]
    iteration: NDArray[np.int64]

    def edges(self) -> NDArray[np.float64]:
        """``(n − 1, 2, 2)`` segments from each non-root node's parent to it, metres."""
        child = np.flatnonzero(self.parents >= 0)
        return np.stack([self.nodes[self.parents[child]], self.nodes[child]], axis=1)


@dataclass(frozen=True)
class SearchResult:
    """What one run of the engine produced.

    Attributes
    ----------
    status
        Success, no path within the budget, invalid start/goal, or the budget spent first.
    path
        ``(k, 2)`` start → goal, metres (empty unless solved).
    cost
        Path length, metres (``inf`` unless solved).
    best_cost
        ``(iterations,)`` best cost after each iteration (``inf`` before the first solution).
    iterations
        Iterations run.
    time_s
        Wall time of the search, seconds.
    time_to_first_s
        Wall time to the first solution, seconds (``nan`` if none).
    iteration_of_first
        Iteration at which the goal was first reached (-1 if never).
    tree
        The final tree.
    samples, sample_sources
        ``(iterations, 2)`` the sample of each iteration, metres, and its :class:`~.samplers.Source`.
    new_node
        ``(iterations,)`` node added at each iteration, -1 if the extension failed.
    rewires
        ``(m, 4)`` rows ``iteration, node, old parent, new parent``.
    """

    status: Status
    path: NDArray[np.float64]
    cost: float
    best_cost: NDArray[np.float64]
    iterations: int
    time_s: float
    time_to_first_s: float
    iteration_of_first: int
    tree: Tree
    samples: NDArray[np.float64] = field(repr=False)
    sample_sources: NDArray[np.int8] = field(repr=False)
    new_node: NDArray[np.int64] = field(repr=False)
    rewires: NDArray[np.int64] = field(repr=False)

    @property
    def success(self) -> bool:
        """Whether a path to the goal was found (:attr:`Status.SUCCESS`)."""
        return self.status is Status.SUCCESS


class Observer:
    """Receives the engine's progress; every method does nothing unless overridden."""

    def on_start(self, ws: Workspace, query: Query) -> None:
        """A search for ``query`` on ``ws`` begins."""

    def on_iteration(
        self,
        iteration: int,
        sample: NDArray[np.float64],
        source: int,
        node: int,
        parent: int,
        position: NDArray[np.float64],
    ) -> None:
        """Iteration ``iteration`` drew ``sample``; ``node`` (-1 if none) was added under ``parent``."""

    def on_rewire(self, iteration: int, node: int, old_parent: int, new_parent: int) -> None:
        """``node`` moved from ``old_parent`` to ``new_parent``."""

    def on_best_cost(self, iteration: int, cost: float, path: NDArray[np.float64]) -> None:
        """A better path (``cost`` metres) was found at ``iteration``."""

    def on_finish(self, result: SearchResult) -> None:
        """The search ended."""


def no_search(query: Query, status: Status) -> SearchResult:
    """The result of a search that never ran (``status`` says why): a tree of the start alone."""
    start = np.asarray(query.start, dtype=np.float64).reshape(1, 2)
    none_i, none_f = np.zeros(0, dtype=np.int64), np.zeros(0)
    return SearchResult(
        status=status,
        path=np.zeros((0, 2)),
        cost=math.inf,
        best_cost=none_f,
        iterations=0,
        time_s=0.0,
        time_to_first_s=math.nan,
        iteration_of_first=-1,
        tree=Tree(start, np.full(1, -1, dtype=np.int64), np.zeros(1), np.full(1, -1, np.int64)),
        samples=np.zeros((0, 2)),
        sample_sources=np.zeros(0, dtype=np.int8),
        new_node=none_i,
        rewires=np.zeros((0, 4), dtype=np.int64),
    )
