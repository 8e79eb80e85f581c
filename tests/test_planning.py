"""One battery for every registered planner, plus the engine's invariants."""

from __future__ import annotations

import gc
import os
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString

from uav_planner.geometry.workspace import Query, Workspace
from uav_planner.io import load_mission
from uav_planner.mission import Mission
from uav_planner.planning.engine import _cell_index, _nearest, grow_tree
from uav_planner.planning.planners import Planner, get_recipe, list_planners
from uav_planner.planning.samplers import UniformSampler
from uav_planner.planning.search import EngineOptions, Observer, SearchResult, Status, Termination

BENCH = sorted((Path(__file__).resolve().parents[1] / "missions" / "bench").glob("*.json"))
SAMPLING = sorted(name for name in list_planners() if get_recipe(name).make_sampler is not None)
"""The recipes on the RRT* engine (the exact one has its own tests in test_shortest.py)."""


@pytest.fixture(scope="module")
def bench_missions() -> list[Mission]:
    return [load_mission(p) for p in BENCH]


@pytest.mark.parametrize("name", sorted(list_planners()))
def test_planner_solves_every_benchmark_map(name: str, bench_missions: list[Mission]) -> None:
    planner = Planner(name, iterations=5000, seed=0)
    for mission in bench_missions:
        result = planner.plan(mission)
        assert result.success, f"{name} failed on {mission.name}"
        ws, q = result.workspace, result.query
        assert ws.path_violations(result.raw_path) == []
        assert ws.path_violations(result.smoothed_path) == []
        assert np.allclose(result.raw_path[0], q.start) and np.allclose(result.raw_path[-1], q.goal)
        # Smoothing lengthens the taut path (≤ raw) only to fit the corners to the vehicle's
        # cut, by at most the cut ratio; and two bends a few cm apart (an exact path round one
        # grown corner) become that corner, which adds under a millimetre.
        ratio = planner.options.smoothing.cut_length_ratio
        assert result.smoothed.length_m <= ratio * result.raw.length_m + 1e-3


@pytest.mark.parametrize("name", SAMPLING)
def test_same_seed_same_path(name: str, dense_mission: Mission) -> None:
    a = Planner(name, iterations=1500, seed=3).plan(dense_mission)
    b = Planner(name, iterations=1500, seed=3).plan(dense_mission)
    c = Planner(name, iterations=1500, seed=4).plan(dense_mission)
    assert np.array_equal(a.raw_path, b.raw_path)
    assert np.array_equal(a.search.tree.nodes, b.search.tree.nodes)
    assert not np.array_equal(a.search.tree.nodes, c.search.tree.nodes)


@pytest.mark.parametrize("name", SAMPLING)
def test_tree_costs_match_parents_and_edges_are_free(name: str, dense_mission: Mission) -> None:
    # The search's own path: no exact floor behind a run that ends without one.
    result = Planner(name, iterations=2000, seed=1, exact_floor=False).plan(dense_mission)
    tree, ws = result.search.tree, result.workspace
    child = np.flatnonzero(tree.parents >= 0)
    assert len(child) == len(tree.nodes) - 1 and tree.parents[0] == -1
    edge = np.hypot(*(tree.nodes[child] - tree.nodes[tree.parents[child]]).T)
    assert np.allclose(tree.costs[child], tree.costs[tree.parents[child]] + edge, atol=1e-6)
    assert np.all(edge <= 10.0 + 1e-9)
    lines = [LineString(e) for e in tree.edges()]
    assert shapely.covers(ws.free, lines).all()
    # The best cost never rises and ends at the path's length.
    best = result.search.best_cost
    assert np.all(np.diff(best[np.isfinite(best)]) <= 1e-9)
    assert best[-1] == pytest.approx(result.raw.length_m)


def test_logs_replay_the_tree(dense_ws: Workspace, dense_query: Query) -> None:
    r = grow_tree(dense_ws, dense_query, UniformSampler(dense_ws), np.random.default_rng(5))
    added = r.new_node[r.new_node >= 0]
    assert np.array_equal(added, np.arange(1, len(r.tree.nodes)))
    parents = np.full(len(r.tree.nodes), -1)
    # First parents are the final ones with each rewire undone, newest first.
    parents[:] = r.tree.parents
    for it, node, old, new in r.rewires[::-1]:
        assert parents[node] == new
        parents[node] = old
        assert r.tree.iteration[node] <= it
    assert np.all(r.tree.iteration[added] == np.flatnonzero(r.new_node >= 0))


def test_termination_limits(dense_ws: Workspace, dense_query: Query) -> None:
    r = grow_tree(
        dense_ws,
        dense_query,
        UniformSampler(dense_ws),
        np.random.default_rng(0),
        termination=Termination(iterations=300),
    )
    assert r.iterations == 300 and len(r.best_cost) == 300
    first = grow_tree(
        dense_ws,
        dense_query,
        UniformSampler(dense_ws),
        np.random.default_rng(0),
        termination=Termination(iterations=20_000, first_solution=True),
    )
    assert first.success and first.iterations == first.iteration_of_first + 1
    tracemalloc.start()
    try:
        timed = grow_tree(
            dense_ws,
            dense_query,
            UniformSampler(dense_ws),
            np.random.default_rng(0),
            termination=Termination(iterations=10_000_000, time_s=0.05),
        )
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert timed.iterations < 10_000_000
    # The arrays grow with the search, not with the iteration cap (10⁷ would need ~2.5 GB).
    assert peak < 50e6, f"peak {peak / 1e6:.0f} MB"


def test_auto_radius_and_invalid_options(dense_ws: Workspace, dense_query: Query) -> None:
    r = grow_tree(
        dense_ws,
        dense_query,
        UniformSampler(dense_ws),
        np.random.default_rng(0),
        EngineOptions(rewire_radius_m="auto"),
        Termination(iterations=3000),
    )
    assert r.status is Status.SUCCESS
    with pytest.raises(ValueError, match="step"):
        EngineOptions(step_m=0)
    with pytest.raises(ValueError, match="radius"):
        EngineOptions(rewire_radius_m=-1)


def test_nearest_lists_the_k_nearest_nodes_in_order() -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        n, cs, k = int(rng.integers(1, 150)), float(rng.uniform(1.0, 12.0)), int(rng.integers(1, 9))
        pos = rng.uniform(0.0, 100.0, (n, 2))
        shp = np.array([int(np.ceil(100.0 / cs))] * 2, dtype=np.int64)
        org = np.zeros(2)
        head, nxt = np.full(shp[0] * shp[1], -1, dtype=np.int64), np.full(n, -1, dtype=np.int64)
        for j in range(n):
            ix, iy = _cell_index(pos[j, 0], pos[j, 1], org, cs, shp)
            nxt[j], head[iy * shp[0] + ix] = head[iy * shp[0] + ix], j
        x, y = rng.uniform(-10.0, 110.0, 2)
        out, out_d = np.empty(k, dtype=np.int64), np.empty(k)
        m = _nearest(x, y, pos, org, cs, shp, head, nxt, n, out, out_d)
        brute = np.sort(np.hypot(pos[:, 0] - x, pos[:, 1] - y))[:k]
        assert m == min(k, n)
        assert np.allclose(out_d[:m], brute) and np.all(np.diff(out_d[:m]) >= 0)
        assert np.allclose(np.hypot(*(pos[out[:m]] - [x, y]).T), out_d[:m])


def test_steering_from_the_next_nearest_node_wastes_fewer_samples(
    dense_ws: Workspace, dense_query: Query
) -> None:
    failed = {}
    for k in (1, 8):
        r = grow_tree(
            dense_ws,
            dense_query,
            UniformSampler(dense_ws),
            np.random.default_rng(2),
            EngineOptions(steer_candidates=k),
            Termination(iterations=1000),
        )
        failed[k] = int((r.new_node < 0).sum())
        edges = [LineString(e) for e in r.tree.edges()]
        assert shapely.covers(dense_ws.free, edges).all()
        step = np.hypot(*(r.tree.nodes[1:] - r.tree.nodes[r.tree.parents[1:]]).T)
        assert np.all(step <= 10.0 + 1e-9)
    # Textbook RRT* drops a sample whose nearest node is behind a wall; trying the next
    # nearest nodes grows the tree with most of those samples instead.
    assert failed[8] < 0.7 * failed[1]
    with pytest.raises(ValueError, match="steer candidates"):
        EngineOptions(steer_candidates=0)


def test_cached_engine_reloads_in_a_new_process(tmp_path: Path) -> None:
    """Numba's on-disk cache, written by one process and read by the next, must run the same.

    For each module with kernels that call into another module's (the engine and the samplers
    call the geometry kernels), its cache is dropped, rebuilt by a process that read everything
    else from the cache, then read by a fresh process: the sequence under which an earlier form
    of the engine kernel crashed (native names that depend on the order of compilation; the
    crash needs the neural planner built first, as here).
    """
    code = (
        "from uav_planner.io import load_mission\n"
        "from uav_planner.planning.planners import Planner\n"
        f"m = load_mission({str(BENCH[-1])!r})\n"  # sparse_5: RRT* solves it too
        "for name in ('neural-informed-rrt-star', 'rrt-star'):\n"
        "    assert Planner(name, iterations=1000).plan(m).success, name\n"
        "print('solved')\n"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}

    def run() -> None:
        p = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300
        )
        assert p.returncode == 0, p.stderr[-2000:]
        assert p.stdout.strip() == "solved"

    run()  # compiles everything
    for module in ("engine", "samplers", "kernels"):
        for f in tmp_path.rglob(f"{module}.*"):
            f.unlink()
        run()  # compiles this module's kernels, the others read from the cache
        run()  # reads everything from the cache


class _Marks(Observer):
    """Notes how many collections had started when the search began and when it ended."""

    def __init__(self, seen: list[str]) -> None:
        self.seen = seen
        self.marks: list[int] = []

    def on_start(self, ws: Workspace, query: Query) -> None:
        self.marks.append(len(self.seen))

    def on_finish(self, result: SearchResult) -> None:
        self.marks.append(len(self.seen))


def test_no_garbage_collection_inside_the_timed_search(
    dense_ws: Workspace, dense_query: Query
) -> None:
    planner = Planner("rrt-star", iterations=300, seed=0)
    seen: list[str] = []
    marks = _Marks(seen)

    def note(phase: str, info: dict[str, int]) -> None:
        seen.append(phase)

    threshold = gc.get_threshold()
    gc.set_threshold(1)  # any allocation of a container starts a collection
    gc.callbacks.append(note)
    try:
        result = planner.plan(
            dense_ws, start=dense_query.start, goal=dense_query.goal, observer=marks
        )
    finally:
        gc.callbacks.remove(note)
        gc.set_threshold(*threshold)
    assert result.search.iterations == 300
    start, end = marks.marks
    assert end == start, "a collection ran during the search"
    assert gc.isenabled()
    gc.disable()
    try:
        planner.plan(dense_ws, start=dense_query.start, goal=dense_query.goal)
        assert not gc.isenabled()  # the caller's choice is kept
    finally:
        gc.enable()
