"""The order and corners of a sweep's cells: 2-opt on the order, dynamic programming on corners.

A cell (:mod:`.coverage`) is flown from one of four corners; ``ways[c][k]`` is cell ``c``'s
``(m, 2, 2)`` transects flown from corner ``k``. Both improvements weigh the straight gaps between
one cell's exit and the next one's entry (a lower bound of the routes between them);
:func:`~.coverage.plan_sweep` keeps the result only when the routed path is shorter.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

TWO_OPT_PASSES = 4
"""Passes of 2-opt over the order of the cells (each pass tries every reversal once)."""

Ways = list[list[NDArray[np.float64]]]
"""Each cell's transects from each of its four corners, metres."""


def _gap(a: NDArray[np.float64] | None, b: NDArray[np.float64]) -> float:
    return 0.0 if a is None else float(np.hypot(*(b - a)))


def two_opt(
    order: list[tuple[int, int]],
    ways: Ways,
    start: NDArray[np.float64] | None,
    line_counts: list[int] | None,
) -> list[tuple[int, int]]:
    """``order`` improved by 2-opt on the straight gaps between cells (an open path).

    Reversing a run of cells flies each of them backwards: from its exit corner, which is the
    corner ``k ^ 1`` (lines in the other order), ``^ 2`` more when the cell has an odd number of
    lines (its last transect runs as its first): ``line_counts`` gives each cell's lines. With
    alternate transects a cell flown backwards is no corner's pattern: ``None`` keeps the order.
    """
    if line_counts is None or len(order) < 3:
        return order
    counts = line_counts

    def rev(c: int, k: int) -> tuple[int, int]:
        return c, k ^ 1 ^ (2 if counts[c] % 2 else 0)

    def entry(ck: tuple[int, int]) -> NDArray[np.float64]:
        return ways[ck[0]][ck[1]][0, 0]

    def exit_(ck: tuple[int, int]) -> NDArray[np.float64]:
        return ways[ck[0]][ck[1]][-1, 1]

    tour = list(order)
    n = len(tour)
    for _ in range(TWO_OPT_PASSES):
        changed = False
        for i in range(n - 1):
            before = exit_(tour[i - 1]) if i else start
            for j in range(i + 1, n):
                old = _gap(before, entry(tour[i])) + (
                    _gap(exit_(tour[j]), entry(tour[j + 1])) if j + 1 < n else 0.0
                )
                new = _gap(before, entry(rev(*tour[j]))) + (
                    _gap(exit_(rev(*tour[i])), entry(tour[j + 1])) if j + 1 < n else 0.0
                )
                if new < old - 1e-6:
                    tour[i : j + 1] = [rev(*ck) for ck in reversed(tour[i : j + 1])]
                    changed = True
        if not changed:
            break
    return tour


def orient(
    order: list[tuple[int, int]],
    ways: Ways,
    start: NDArray[np.float64] | None,
) -> list[tuple[int, int]]:
    """The corner of each cell of ``order`` that makes the straight gaps least (dynamic programming)."""
    cost = np.array([_gap(start, ways[order[0][0]][k][0, 0]) for k in range(4)])
    back: list[NDArray[np.int64]] = []
    for (c0, _), (c1, _) in itertools.pairwise(order):
        exits = np.asarray([w[-1, 1] for w in ways[c0]])
        entries = np.asarray([w[0, 0] for w in ways[c1]])
        step = cost[:, None] + np.hypot(
            *(exits[:, None, :] - entries[None, :, :]).transpose(2, 0, 1)
        )
        back.append(np.argmin(step, axis=0))
        cost = step.min(axis=0)
    k = int(np.argmin(cost))
    corners = [k]
    for b in reversed(back):
        k = int(b[k])
        corners.append(k)
    return [(c, k) for (c, _), k in zip(order, reversed(corners), strict=True)]
