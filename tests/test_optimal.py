"""The visibility-graph optimum against an independent grid search and against RRT*."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from uav_planner.geometry.workspace import Query, Workspace
from uav_planner.io import load_mission
from uav_planner.planning.engine import grow_tree
from uav_planner.planning.optimal import shortest_path
from uav_planner.planning.samplers import InformedSampler
from uav_planner.planning.search import Termination

BENCH = Path(__file__).resolve().parents[1] / "missions" / "bench"

# 16-connected moves: within 2.6 % of any straight direction's length.
MOVES = [(1, 0), (0, 1), (1, 1), (1, -1), (2, 1), (1, 2), (2, -1), (1, -2)]


def _grid_length(ws: Workspace, q: Query, cell: float) -> float:
    xmin, ymin, xmax, ymax = ws.bounds
    nx, ny = int((xmax - xmin) / cell) + 1, int((ymax - ymin) / cell) + 1
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    pts = np.stack([xmin + (ix.ravel() + 0.5) * cell, ymin + (iy.ravel() + 0.5) * cell], 1)
    rows, cols, w = [], [], []
    for dx, dy in MOVES:
        jx, jy = ix + dx, iy + dy
        ok = (jx >= 0) & (jx < nx) & (jy >= 0) & (jy < ny)
        a, b = (ix * ny + iy)[ok], (jx * ny + jy)[ok]
        free = ws.segments_free(pts[a], pts[b])
        rows.append(a[free])
        cols.append(b[free])
        w.append(np.full(free.sum(), cell * np.hypot(dx, dy)))
    n = nx * ny
    g = coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    # Join start and goal to their nearest cell centres that they see.
    extra = np.stack([q.start, q.goal])
    near = [
        int(
            np.argmin(
                np.hypot(*(pts - p).T) + 1e9 * ~ws.segments_free(np.repeat(p[None], n, 0), pts)
            )
        )
        for p in extra
    ]
    d = dijkstra(g, directed=False, indices=near[0])[near[1]]
    return float(d + np.hypot(*(pts[near[0]] - q.start)) + np.hypot(*(pts[near[1]] - q.goal)))


@pytest.mark.parametrize("name", ["dense_1", "medium_3"])
def test_optimum_matches_a_fine_grid_search(name: str) -> None:
    mission = load_mission(BENCH / f"{name}.json")
    ws = Workspace.from_mission(mission)
    q = ws.mission_query(mission)
    opt, path = shortest_path(ws, q)
    assert ws.path_violations(path) == []
    grid = _grid_length(ws, q, 1.0)
    assert opt * 0.985 <= grid <= opt * 1.04


def test_no_planner_beats_the_optimum() -> None:
    mission = load_mission(BENCH / "dense_2.json")
    ws = Workspace.from_mission(mission)
    q = ws.mission_query(mission)
    opt, _ = shortest_path(ws, q)
    r = grow_tree(
        ws,
        q,
        InformedSampler(ws, q),
        np.random.default_rng(0),
        termination=Termination(iterations=6000),
    )
    assert r.success and opt <= r.cost
    assert q.straight_m <= opt
