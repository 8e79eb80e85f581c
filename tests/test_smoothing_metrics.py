"""Smoothing: at most the cut ratio longer, never out of free space, corner cuts kept clear."""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from uav_planner.geometry.workspace import Query, Workspace
from uav_planner.io import load_mission
from uav_planner.planning.engine import grow_tree
from uav_planner.planning.metrics import ompl_smoothness, path_length, smoothness_rad
from uav_planner.planning.optimal import shortest_path
from uav_planner.planning.planners import Planner
from uav_planner.planning.samplers import UniformSampler
from uav_planner.planning.search import Termination, Tree
from uav_planner.planning.smoothing import SmoothingOptions, densify, round_corners, smooth
from uav_planner.planning.taut import shortcut, tauten
from uav_planner.planning.waypoints import (
    clear_cuts,
    corner_stops,
    flown_path,
    merge_short_legs,
)

ROOT = Path(__file__).resolve().parents[1]
BENCH = sorted((ROOT / "missions" / "bench").glob("*.json"))


@pytest.mark.parametrize("path", BENCH, ids=[p.stem for p in BENCH])
def test_smoothing_is_shorter_and_free(path: Path) -> None:
    mission = load_mission(path)
    ws = Workspace.from_mission(mission)
    q = ws.mission_query(mission)
    r = grow_tree(
        ws, q, UniformSampler(ws), np.random.default_rng(0), termination=Termination(5000)
    )
    assert r.success
    raw = r.path
    for radius in (0.0, 3.0, 10.0):
        options = SmoothingOptions(turn_radius_m=radius, waypoint_spacing_m=15.0)
        s = smooth(ws, raw, options)
        # Fitting the corners to the vehicle's cut may lengthen the taut path (≤ raw) a little.
        assert path_length(s) <= options.cut_length_ratio * path_length(raw) + 1e-9
        assert ws.path_violations(s) == []
        assert np.allclose(s[0], q.start) and np.allclose(s[-1], q.goal)
        assert np.all(np.hypot(*np.diff(s, axis=0).T) <= 15.0 + 1e-9)
    assert smoothness_rad(smooth(ws, raw)) < smoothness_rad(raw)
    # Flyable: no leg shorter than the acceptance radius, and the track of a vehicle that turns
    # within it for the next waypoint (cutting each corner) stays free.
    for accept in (2.0, 4.0):
        s = smooth(ws, raw, SmoothingOptions(acceptance_radius_m=accept))
        # A leg whose both ends are needed to get round a zone may stay short; rare.
        assert (np.hypot(*np.diff(s, axis=0).T) < accept).sum() <= 1
        assert ws.path_violations(s) == []
        stops = corner_stops(ws, s, accept)
        assert ws.path_violations(flown_path(s, accept, stops)) == []


def test_metrics_on_known_shapes() -> None:
    square = [[0, 0], [10, 0], [10, 10]]
    assert path_length(square) == pytest.approx(20.0)
    assert smoothness_rad(square) == pytest.approx(math.pi / 2)
    assert ompl_smoothness(square) == pytest.approx((2 * (math.pi / 2) / 20) ** 2)
    assert smoothness_rad([[0, 0], [5, 0], [10, 0]]) == 0.0
    assert smoothness_rad([[0, 0], [5, 0], [5, 0], [5, 5]]) == pytest.approx(math.pi / 2)
    assert path_length(np.zeros((0, 2))) == math.inf


def test_flown_path_turns_within_the_acceptance_radius() -> None:
    track = flown_path([[0, 0], [10, 0], [10, 10], [20, 10]], 2.0)
    # From (8, 0) it heads for (10, 10) and turns 2 m before it, on that line.
    turn = np.array([10.0, 10.0]) - np.array([2.0, 10.0]) * (2.0 / math.hypot(2.0, 10.0))
    assert np.allclose(track, np.array([[0, 0], [8, 0], turn, [20, 10]]), atol=1e-9)
    stopped = flown_path([[0, 0], [10, 0], [10, 10], [20, 10]], 2.0, stops=(1,))
    assert np.allclose(stopped[1], [10, 0])
    assert np.allclose(flown_path([[0, 0], [1, 0], [5, 0]], 2.0), [[0, 0], [0, 0], [5, 0]])


def test_short_legs_merge_only_where_free() -> None:
    ws = Workspace.from_local(shapely.box(0, 0, 100, 100), [shapely.box(40, 20, 60, 100)])
    p = np.array([[5.0, 5.0], [40.0, 5.0], [40.5, 5.2], [41.0, 5.0], [90.0, 5.0]])
    merged = merge_short_legs(ws, p, 2.0)
    assert np.hypot(*np.diff(merged, axis=0).T).min() >= 2.0
    assert np.allclose(merged[[0, -1]], p[[0, -1]])
    # Around a wall, the corner points cannot go: the detour keeps them.
    detour = np.array([[5.0, 50.0], [39.0, 19.0], [40.0, 19.0], [61.0, 19.0], [95.0, 50.0]])
    kept = merge_short_legs(ws, detour, 2.0)
    assert ws.path_violations(kept) == []
    assert len(kept) >= 4


def test_densify_keeps_vertices() -> None:
    d = densify([[0, 0], [10, 0], [10, 3]], 4.0)
    assert np.allclose(d[[0, 3, 4]], [[0, 0], [10, 0], [10, 3]])
    assert path_length(d) == pytest.approx(13.0)


@pytest.fixture(scope="module")
def dense_tree(dense_ws: Workspace, dense_query: Query) -> Tree:
    """An RRT* tree on dense_1: every root-to-node chain in it is a free path."""
    r = grow_tree(
        dense_ws,
        dense_query,
        UniformSampler(dense_ws),
        np.random.default_rng(1),
        termination=Termination(800),
    )
    return r.tree


@settings(max_examples=100)
@given(
    node=st.integers(1, 10**6),
    radius=st.floats(0.0, 20.0),
    spacing=st.none() | st.floats(1.0, 50.0),
)
def test_smoothing_lengthens_a_free_path_at_most_by_the_cut_ratio(
    dense_ws: Workspace, dense_tree: Tree, node: int, radius: float, spacing: float | None
) -> None:
    chain = [node % len(dense_tree.nodes)]
    while dense_tree.parents[chain[-1]] >= 0:
        chain.append(int(dense_tree.parents[chain[-1]]))
    raw = dense_tree.nodes[chain[::-1]]
    accept = min(2.0, (spacing or 4.0) / 2)  # a spacing below twice the radius is refused
    options = SmoothingOptions(
        turn_radius_m=radius, waypoint_spacing_m=spacing, acceptance_radius_m=accept
    )
    s = smooth(dense_ws, raw, options)
    assert path_length(s) <= options.cut_length_ratio * path_length(raw) + 1e-9
    assert np.array_equal(s[0], raw[0]) and np.allclose(s[-1], raw[-1])
    assert dense_ws.path_violations(s) == []


def test_tauten_pulls_a_detour_to_the_shortest_path_of_its_class() -> None:
    # Over the top of a wall: the shortest path of that class bends at the wall's two top corners.
    ws = Workspace.from_local(shapely.box(0, 0, 100, 100), [shapely.box(40, 0, 60, 60)])
    q = ws.query((10.0, 10.0), (90.0, 10.0))
    detour = np.array([[10, 10], [5, 95], [50, 98], [95, 95], [90, 10]], dtype=float)
    assert ws.segments_free(detour[:-1], detour[1:]).all()
    optimum, _ = shortest_path(ws, q)
    t = tauten(ws, detour)
    assert ws.segments_free(t[:-1], t[1:]).all()
    assert np.array_equal(t[0], detour[0]) and np.array_equal(t[-1], detour[-1])
    assert optimum <= path_length(t) <= optimum * (1 + 2e-3) < path_length(shortcut(ws, detour))


@pytest.mark.parametrize("path", BENCH[::5], ids=[p.stem for p in BENCH[::5]])
def test_tauten_never_lengthens_and_stays_free(path: Path) -> None:
    mission = load_mission(path)
    ws = Workspace.from_mission(mission)
    q = ws.mission_query(mission)
    r = grow_tree(
        ws, q, UniformSampler(ws), np.random.default_rng(1), termination=Termination(3000)
    )
    assert r.success
    t = tauten(ws, r.path)
    assert path_length(t) <= path_length(r.path) + 1e-9
    assert ws.path_violations(t) == [] and ws.segments_free(t[:-1], t[1:]).all()
    assert path_length(t) >= shortest_path(ws, q)[0] - 1e-6


def _taut_length(ws: Workspace, raw: np.ndarray) -> float:
    return path_length(tauten(ws, shortcut(ws, raw)))


def test_corner_cuts_keep_the_clearance_without_holds() -> None:
    # Round two blocks at 2 m: the taut route touches the clearance at each corner, so every
    # corner used to be held; now each waypoint lies beyond its corner and the vehicle turns there.
    blocks = [shapely.box(60, 40, 120, 160), shapely.box(180, 40, 240, 160)]
    ws = Workspace.from_local(shapely.box(0, 0, 300, 200), blocks, clearance_m=2.0)
    accept = SmoothingOptions().acceptance_radius_m
    for name in ("shortest", "rrt-star"):
        r = Planner(name, seed=0).plan(ws, start=(20, 100), goal=(280, 100))
        s = r.smoothed_path
        assert r.stops == ()
        assert ws.path_violations(s) == [] and ws.path_violations(flown_path(s, accept)) == []
        assert path_length(s) <= 1.01 * _taut_length(ws, r.raw_path)
        assert np.hypot(*np.diff(s, axis=0).T).min() >= accept


def test_benchmark_routes_at_2_m_hold_nowhere_and_stay_within_1_percent() -> None:
    accept = SmoothingOptions().acceptance_radius_m
    held = interior = 0
    for path in BENCH:
        mission = replace(load_mission(path), clearance_m=2.0)
        ws = Workspace.from_mission(mission)
        home, goal = (ws.frame.point_to_local(p) for p in (mission.home, mission.goal))
        r = Planner("shortest").plan(ws, start=home, goal=goal)
        if not r.success:  # dense_1's start is within 2 m of a zone
            continue
        s = r.smoothed_path
        held, interior = held + len(r.stops), interior + len(s) - 2
        assert ws.path_violations(flown_path(s, accept, r.stops)) == []
        assert path_length(s) <= 1.01 * _taut_length(ws, r.raw_path)
        assert np.hypot(*np.diff(s, axis=0).T).min() >= accept
    assert interior >= 30 and held == 0


def test_corners_over_the_length_cap_are_flown_in_parts_not_held() -> None:
    # Over one block at 2 m, each corner's waypoint beyond it costs 1.5 % of the taut route; at
    # a cap of 1.3 % the corners used to be held. Turning part of the way at points before and
    # after each corner costs less, so none is held now.
    ws = Workspace.from_local(
        shapely.box(0, 0, 100, 100), [shapely.box(40, 0, 60, 40)], clearance_m=2.0
    )
    taut = tauten(
        ws, shortcut(ws, Planner("shortest").plan(ws, start=(10, 10), goal=(90, 10)).raw_path)
    )
    p, accept = merge_short_legs(ws, taut, 2.0), 2.0
    one = clear_cuts(ws, p, accept)
    assert len(one) == 4 and path_length(one) > 1.013 * path_length(taut)
    s = clear_cuts(ws, p, accept, max_length_m=1.013 * path_length(taut))
    assert len(s) > 4 and path_length(s) <= 1.013 * path_length(taut)
    assert corner_stops(ws, s, accept) == ()
    assert ws.path_violations(s) == [] and ws.path_violations(flown_path(s, accept)) == []
    assert np.hypot(*np.diff(s, axis=0).T).min() >= accept
    # Past the deadline the costliest corner is held at once, within the cap and still free.
    late = clear_cuts(ws, p, accept, max_length_m=1.013 * path_length(taut), deadline=0.0)
    stops = corner_stops(ws, late, accept)
    assert len(late) == 4 and len(stops) == 1
    assert path_length(late) <= 1.013 * path_length(taut)
    assert ws.path_violations(flown_path(late, accept, stops)) == []


@pytest.mark.parametrize(
    ("name", "start", "goal", "most"),
    [
        # Holding the corners over the cap once left one leg not free, and the whole route came
        # back unchanged: a hold at 14 of 14 and 19 of 19 interior waypoints.
        ("dense_4", (121.5896315003865, 207.63747934299465), (181.43, 2.6921380951494323), 2),
        ("dense_2", (208.52, 130.03), (60.97, 206.47), 5),
    ],
)
def test_corners_held_for_the_cap_leave_the_rest_fitted(
    name: str, start: tuple[float, float], goal: tuple[float, float], most: int
) -> None:
    mission = replace(load_mission(ROOT / "missions" / "bench" / f"{name}.json"), clearance_m=2.0)
    ws = Workspace.from_mission(mission)
    r = Planner("shortest").plan(ws, start=start, goal=goal)
    s, accept = r.smoothed_path, r.acceptance_radius_m
    assert len(s) - 2 >= 6 and 1 <= len(r.stops) <= most
    assert ws.path_violations(flown_path(s, accept, r.stops)) == []
    assert path_length(s) <= 1.01 * _taut_length(ws, r.raw_path)


def test_a_plan_without_our_key_has_no_waypoints_cm_apart(tmp_path: Path) -> None:
    # With a clearance of 0 (once the default for a plan without the uavPlanner key) the exact
    # path bent at three points 2 cm apart round each zone corner's 5 cm planning margin, and
    # each was a waypoint.
    plan = json.loads((ROOT / "missions" / "default.plan").read_text())
    del plan["uavPlanner"]
    (tmp_path / "bare.plan").write_text(json.dumps(plan))
    mission = load_mission(tmp_path / "bare.plan", clearance_m=0.0)
    assert mission.clearance_m == 0
    r = Planner("shortest").plan(mission)
    legs = np.hypot(*np.diff(r.smoothed_path, axis=0).T)
    assert len(r.raw_path) > len(r.smoothed_path) and legs.min() >= r.acceptance_radius_m
    assert r.stops == ()
    assert r.workspace.path_violations(flown_path(r.smoothed_path, r.acceptance_radius_m)) == []


def test_corners_not_yet_rounded_when_the_deadline_passes_stay_sharp() -> None:
    """round_corners keeps the budget: past its deadline the rest of the corners stay sharp."""
    ws = Workspace.from_local(shapely.box(0, 0, 200, 200), [])
    zigzag = np.array([[10.0, 10.0], [60.0, 60.0], [110.0, 10.0], [160.0, 60.0], [190.0, 10.0]])
    rounded = round_corners(ws, zigzag, 10.0)
    assert len(rounded) > len(zigzag)
    sharp = round_corners(ws, zigzag, 10.0, deadline=time.perf_counter() - 1.0)
    assert np.array_equal(sharp, zigzag)  # every corner sharp, none lost
    assert ws.segments_free(sharp[:-1], sharp[1:]).all()
