"""Recordings read back with rerun's own reader; figures written at the expected size."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import matplotlib.image
import numpy as np
from rerun.chunk import RrdReader

from uav_planner.geometry.workspace import Query, Workspace
from uav_planner.planning.planners import Planner
from uav_planner.viz.plot import plot_comparison, plot_convergence, plot_plan
from uav_planner.viz.record import RerunRecorder


def _rows(path: Path) -> Counter[str]:
    rows: Counter[str] = Counter()
    for chunk in RrdReader(str(path)).stream().to_chunks():
        rows[chunk.entity_path] += chunk.num_rows
    return rows


def test_recording_holds_the_run(dense_ws: Workspace, dense_query: Query, tmp_path: Path) -> None:
    out = tmp_path / "run.rrd"
    rec = RerunRecorder(out, "informed-rrt-star")
    result = Planner("informed-rrt-star", iterations=3000, seed=0).plan(
        dense_ws, start=dense_query.start, goal=dense_query.goal, observer=rec
    )
    rec.finish(result)
    rows = _rows(out)
    for entity in (
        "/world/fence",
        "/world/no_fly/raw",
        "/world/no_fly/buffered",
        "/grid/obstacles",
        "/world/tree/edges",
        "/world/samples/uniform",
        "/world/samples/informed",
        "/world/path/best",
        "/world/informed/ellipse",
        "/world/path/raw",
        "/world/path/smoothed",
        "/world/mission/waypoints",
    ):
        assert rows[entity] > 0, entity
    assert rows["/plots/best_cost"] == result.search.iterations == 3000
    assert rows["/plots/tree_size"] == 3000
    assert rows["/world/path/best"] == rows["/world/informed/ellipse"] >= 1
    assert out.stat().st_size < 2_000_000


def test_ten_thousand_iterations_stay_small(
    dense_ws: Workspace, dense_query: Query, tmp_path: Path
) -> None:
    out = tmp_path / "long.rrd"
    rec = RerunRecorder(out, "rrt-star")
    planner = Planner("rrt-star", iterations=10_000, seed=0)
    rec.finish(planner.plan(dense_ws, start=dense_query.start, goal=dense_query.goal, observer=rec))
    assert _rows(out)["/plots/tree_size"] == 10_000
    assert out.stat().st_size < 20_000_000


def test_figures_have_the_expected_size(
    dense_ws: Workspace, dense_query: Query, tmp_path: Path
) -> None:
    results = {
        n: Planner(n, iterations=2000, seed=0).plan(
            dense_ws, start=dense_query.start, goal=dense_query.goal
        )
        for n in ("rrt-star", "informed-rrt-star")
    }
    plot_plan(results["rrt-star"], tmp_path / "plan.png")
    plot_comparison(results, tmp_path / "fig1.png", title="dense_1")
    plot_convergence(
        {n: r.search.best_cost[None] for n, r in results.items()}, tmp_path / "conv.png"
    )
    assert matplotlib.image.imread(tmp_path / "plan.png").shape[:2] == (800, 800)
    assert matplotlib.image.imread(tmp_path / "fig1.png").shape[:2] == (1200, 1200)
    assert matplotlib.image.imread(tmp_path / "conv.png").shape[:2] == (500, 800)
    assert np.any(matplotlib.image.imread(tmp_path / "fig1.png")[:, :, :3] < 0.5)
