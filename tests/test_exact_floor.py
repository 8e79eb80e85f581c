"""The exact floor: a sampling search that ends without a path hands the query to ``shortest``.

The route is then the exact planner's, said so in the result and its JSON; the paper's success
(:attr:`PlanResult.sampled`) stays the search's own.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shapely

from uav_planner.cli import main
from uav_planner.geometry.workspace import Query, Workspace
from uav_planner.planning.planners import Planner
from uav_planner.planning.shortest import mesh_ready, navigation_mesh, shortest_path

ROOT = Path(__file__).resolve().parents[1]


def test_a_search_without_a_path_gets_the_exact_route(
    dense_ws: Workspace, dense_query: Query
) -> None:
    r = Planner("rrt-star", iterations=3, seed=0).plan(
        dense_ws, start=dense_query.start, goal=dense_query.goal
    )
    assert not r.search.success and r.search.iterations == 3  # the search itself failed
    assert r.success and not r.sampled and r.floor is not None and r.floor.success
    cost, path = shortest_path(dense_ws, dense_query)
    assert np.allclose(r.raw_path, path) and r.raw.length_m == pytest.approx(cost)
    dense_ws.check_route(r.smoothed_path)  # the floor's route is smoothed and checked as any
    d = r.to_dict()
    assert d["success"] is True and d["exact_floor"] is True and d["iterations"] == 3


def test_the_floor_is_an_option(dense_ws: Workspace, dense_query: Query) -> None:
    r = Planner("rrt-star", iterations=3, seed=0, exact_floor=False).plan(
        dense_ws, start=dense_query.start, goal=dense_query.goal
    )
    assert not r.success and r.floor is None and r.to_dict()["exact_floor"] is False


def test_a_search_that_finds_the_path_has_no_floor(dense_ws: Workspace, dense_query: Query) -> None:
    r = Planner("rrt-star", iterations=3000, seed=0).plan(
        dense_ws, start=dense_query.start, goal=dense_query.goal
    )
    assert r.success and r.sampled and r.floor is None and r.to_dict()["exact_floor"] is False


def test_with_a_budget_the_floor_waits_for_a_built_mesh(
    dense_ws: Workspace, dense_query: Query
) -> None:
    ws = Workspace.from_local(
        shapely.box(0.0, 0.0, 224.0, 224.0), list(dense_ws.zones.values()), clearance_m=1.0
    )
    planner = Planner("rrt-star", iterations=3, seed=0, time_budget_s=30.0)
    start, goal = dense_query.start, dense_query.goal
    assert not mesh_ready(ws)
    r = planner.plan(ws, start=start, goal=goal)
    assert r.floor is None and not r.success  # building a mesh could take longer than a budget
    navigation_mesh(ws)
    assert mesh_ready(ws)
    r = planner.plan(ws, start=start, goal=goal)
    assert r.floor is not None and r.success and not r.sampled


def test_an_unreachable_goal_is_said_to_be_unreachable(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    walled = {
        "frame": "local",
        "fence": [[0, 0], [200, 0], [200, 200], [0, 200]],
        "no_fly": [[[100, -10], [110, -10], [110, 210], [100, 210]]],
        "start": [20, 100],
        "goal": [180, 100],
        "clearance_m": 1.0,
    }
    path = tmp_path / "walled.json"
    path.write_text(json.dumps(walled))
    rc = main(["plan", str(path), "--planner", "rrt-star", "--iterations", "50"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(err) == 1 and "cannot be reached" in err[0], err


def test_the_cli_says_the_route_is_the_exact_planners(
    capsys: pytest.CaptureFixture[str],
) -> None:
    m = str(ROOT / "missions" / "bench" / "dense_1.json")
    assert main(["plan", m, "--planner", "rrt-star", "--iterations", "3"]) == 0
    out = capsys.readouterr().out
    assert "the route is the exact planner's" in out
    assert main(["plan", m, "--planner", "rrt-star", "--iterations", "3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["exact_floor"] is True
