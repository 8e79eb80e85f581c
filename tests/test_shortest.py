"""The exact planner: equal to two independent optima, never beaten, and a full planner."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.polygon import orient

from uav_planner.bench import scale
from uav_planner.cli import main
from uav_planner.geometry.navmesh import NavMesh, _triangulate, build_mesh
from uav_planner.geometry.workspace import Query, Workspace
from uav_planner.io import load_mission
from uav_planner.planning.optimal import shortest_path as visibility_optimum
from uav_planner.planning.planners import Planner
from uav_planner.planning.search import Status
from uav_planner.planning.shortest import navigation_mesh, shortest_path
from uav_planner.planning.smoothing import SmoothingOptions

BENCH = sorted((Path(__file__).resolve().parents[1] / "missions" / "bench").glob("*.json"))
SEED = scale.SCALE_SEED_BASE + 321
REL = 1e-6


def _bench(path: Path) -> tuple[Workspace, Query]:
    mission = load_mission(path)
    ws = Workspace.from_mission(mission)
    return ws, ws.mission_query(mission)


def _city(k: int) -> tuple[Workspace, Query]:
    doc = scale.city(k, SEED)
    ws = Workspace.from_local(
        Polygon(doc["fence"]), [Polygon(z) for z in doc["no_fly"]], clearance_m=doc["clearance_m"]
    )
    return ws, ws.query(doc["start"], doc["goal"])


def _check_path(ws: Workspace, q: Query, length: float, path: np.ndarray) -> None:
    assert np.array_equal(path[0], q.start) and np.array_equal(path[-1], q.goal)
    assert length == pytest.approx(float(np.hypot(*np.diff(path, axis=0).T).sum()), rel=1e-12)
    assert ws.path_violations(path) == []


@pytest.mark.parametrize("path", BENCH, ids=[p.stem for p in BENCH])
def test_equals_the_visibility_graph_optimum_on_the_bench_maps(path: Path) -> None:
    ws, q = _bench(path)
    want, _ = visibility_optimum(ws, q)
    got, route = shortest_path(ws, q, margin=False)
    assert got == pytest.approx(want, rel=REL)
    _check_path(ws, q, got, route)
    # In the planners' free space (the margin kept too) it is a little longer, never shorter.
    planning, route = shortest_path(ws, q)
    assert got <= planning <= got * 1.01
    _check_path(ws, q, planning, route)


def test_equals_the_visibility_graph_optimum_on_a_small_city() -> None:
    ws, q = _city(4)
    want, _ = visibility_optimum(ws, q)
    got, route = shortest_path(ws, q, margin=False)
    assert got == pytest.approx(want, rel=REL)
    _check_path(ws, q, got, route)


@pytest.mark.parametrize("name", ["sparse_3", "medium_3"])
def test_equals_the_visibility_graph_optimum_between_random_points(name: str) -> None:
    ws, _ = _bench(next(p for p in BENCH if p.stem == name))
    rng = np.random.default_rng(11)
    xmin, ymin, xmax, ymax = ws.bounds
    pts = rng.uniform([xmin, ymin], [xmax, ymax], (400, 2))
    pts = pts[ws.points_free(pts)][:12]
    for a, b in zip(pts[::2], pts[1::2], strict=True):
        q = Query(a, b)
        assert shortest_path(ws, q, margin=False)[0] == pytest.approx(
            visibility_optimum(ws, q)[0], rel=REL
        )


@pytest.mark.slow
@pytest.mark.parametrize("k", [5, 6, 7, 8])
def test_equals_the_visibility_graph_optimum_on_cities(k: int) -> None:
    ws, q = _city(k)
    want, _ = visibility_optimum(ws, q)
    assert shortest_path(ws, q, margin=False)[0] == pytest.approx(want, rel=REL)


def _extremity_length(ws: Workspace, q: Query) -> float:
    """The length extremitypathfinder finds in the part of the free space holding the start."""
    epf = pytest.importorskip("extremitypathfinder")
    part = next(g for g in getattr(ws.free, "geoms", [ws.free]) if g.covers(Point(q.start)))
    part = orient(part, sign=1.0)  # exterior counter-clockwise, holes clockwise
    env = epf.PolygonEnvironment()
    env.store(
        [tuple(c) for c in part.exterior.coords[:-1]],
        [[tuple(c) for c in r.coords[:-1]] for r in part.interiors],
        validate=False,  # its own check calls rings that touch at a vertex self-intersecting
    )
    _, length = env.find_shortest_path(tuple(q.start), tuple(q.goal))
    return float(length)


@pytest.mark.parametrize("name", ["dense_1", "medium_3", "sparse_2"])
def test_equals_extremitypathfinder_on_bench_maps(name: str) -> None:
    ws, q = _bench(next(p for p in BENCH if p.stem == name))
    assert shortest_path(ws, q, margin=False)[0] == pytest.approx(_extremity_length(ws, q), rel=REL)


def test_equals_extremitypathfinder_on_a_city() -> None:
    ws, q = _city(4)
    assert shortest_path(ws, q, margin=False)[0] == pytest.approx(_extremity_length(ws, q), rel=REL)


def test_no_sampling_planner_beats_it_on_a_city() -> None:
    # 480 m, 62 buildings: where today's sampling defaults still find paths (the scaling report
    # checks every map of the scale set the same way).
    ws, q = _city(8)
    best, _ = shortest_path(ws, q)
    found = 0
    for name in ("rrt-star", "informed-rrt-star"):
        r = Planner(name, iterations=3000, seed=2).plan(ws, start=q.start, goal=q.goal)
        if r.success:
            found += 1
            assert best <= r.raw.length_m and best <= r.smoothed.length_m + 1e-9
    assert found


def _tiles(mesh: NavMesh, free: shapely.geometry.base.BaseGeometry) -> None:
    """The mesh's polygons cover exactly ``free``, with its boundary vertices and no others."""
    polys = [
        Polygon(mesh.vertices[mesh.poly_verts[a:b]])
        for a, b in zip(mesh.poly_start[:-1], mesh.poly_start[1:], strict=True)
    ]
    assert all(p.exterior.is_ccw and p.area > 0 for p in polys)
    assert sum(p.area for p in polys) == pytest.approx(free.area, rel=1e-12)
    assert shapely.union_all(polys).symmetric_difference(free).area <= 1e-9 * free.area
    corners = np.unique(shapely.get_coordinates(free), axis=0)
    assert np.array_equal(np.unique(mesh.vertices, axis=0), corners)  # no Steiner points
    # The edges with no polygon beyond are the rings' edges, each once.
    ends = mesh.vertices[mesh.poly_verts]
    spans = zip(mesh.poly_start[:-1], mesh.poly_start[1:], strict=True)
    nxt = np.concatenate([np.roll(np.arange(a, b), -1) for a, b in spans])
    open_edge = mesh.poly_nbr < 0
    boundary = shapely.get_parts(
        shapely.linestrings(np.stack([ends[open_edge], ends[nxt][open_edge]], axis=1))
    )
    assert shapely.union_all(boundary).equals(free.boundary)


@pytest.mark.parametrize(
    "free",
    [
        # Two holes that touch at a vertex, one that touches the shell at a vertex.
        Polygon(
            [(0, 0), (100, 0), (100, 100), (0, 100)],
            [
                [(20, 20), (40, 20), (40, 40)],
                [(40, 40), (60, 40), (60, 60)],
                [(0, 50), (10, 45), (10, 55)],
            ],
        ),
        # A hole's corner in the middle of another hole's edge: that edge is split there, and
        # the triangles across its pieces are still on two sides of it.
        Polygon(
            [(0, 0), (100, 0), (100, 100), (0, 100)],
            [[(20, 20), (60, 20), (40, 40)], [(40, 20), (35, 10), (45, 10)]],
        ),
        # An island inside a hole: a point inside the hole may lie in the island.
        shapely.MultiPolygon(
            [
                Polygon(
                    [(0, 0), (100, 0), (100, 100), (0, 100)],
                    [[(20, 20), (80, 20), (80, 80), (20, 80)]],
                ),
                Polygon([(30, 30), (70, 30), (70, 70), (30, 70)], [[(45, 45), (55, 45), (50, 55)]]),
            ]
        ),
    ],
    ids=["touching-holes", "corner-on-edge", "island-in-hole"],
)
def test_the_mesh_tiles_exactly_the_free_space(free: Polygon) -> None:
    assert free.is_valid
    _tiles(build_mesh(free), free)


def test_the_mesh_of_a_city_tiles_exactly_its_free_space() -> None:
    ws, _ = _city(8)
    _tiles(navigation_mesh(ws), ws.planning_free)
    _tiles(navigation_mesh(ws, margin=False), ws.free)


def test_the_triangles_of_a_city_are_counter_clockwise_with_their_neighbours() -> None:
    ws, _ = _city(8)
    verts, tri, neighbours = _triangulate(ws.planning_free)
    a, b, c = verts[tri[:, 0]], verts[tri[:, 1]], verts[tri[:, 2]]
    area2 = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    assert (area2 > 0).all()  # none flat
    # The triangle across edge i (corner i to i + 1) holds that edge the other way round.
    t, i = np.nonzero(neighbours >= 0)
    u, v = tri[t, i], tri[t, (i + 1) % 3]
    other = tri[neighbours[t, i]]
    assert ((other == u[:, None]).any(axis=1) & (other == v[:, None]).any(axis=1)).all()
    assert (neighbours[neighbours[t, i]] == t[:, None]).any(axis=1).all()


def test_crossing_rings_are_one_line_error() -> None:
    bowtie = Polygon([(0, 0), (10, 10), (10, 0), (0, 10)])
    with pytest.raises(ValueError) as err:
        build_mesh(bowtie)
    message = str(err.value)
    assert message.startswith("the free space's rings cross: ") and "\n" not in message


def test_start_and_goal_on_the_boundary() -> None:
    fence = shapely.box(0.0, 0.0, 100.0, 60.0)
    ws = Workspace.from_local(fence, [shapely.box(40.0, 0.0, 60.0, 45.0)])
    # On the fence's edge and on a zone's corner: inside the closed free space.
    q = Query(np.array([0.0, 10.0]), np.array([60.0, 45.0]))
    want, _ = visibility_optimum(ws, q)
    got, route = shortest_path(ws, q, margin=False)
    assert got == pytest.approx(want, rel=REL)
    assert got == pytest.approx(np.hypot(40.0, 35.0) + 20.0, rel=REL)
    _check_path(ws, q, got, route)


def test_unreachable_goal_fails_like_the_sampling_planners() -> None:
    fence = shapely.box(0.0, 0.0, 100.0, 60.0)
    ws = Workspace.from_local(fence, [shapely.box(40.0, -5.0, 60.0, 65.0)])
    length, route = shortest_path(ws, ws.query((10, 30), (90, 30)))
    assert length == np.inf and route.shape == (0, 2)
    exact = Planner("shortest").plan(ws, start=(10, 30), goal=(90, 30))
    sampled = Planner("rrt-star", iterations=200).plan(ws, start=(10, 30), goal=(90, 30))
    for r in (exact, sampled):
        assert not r.success and r.search.status is Status.NO_PATH
        assert r.raw_path.shape == r.smoothed_path.shape == (0, 2)
        assert r.to_dict()["success"] is False and r.to_dict()["waypoints"] == []


def test_zones_added_and_removed_between_queries() -> None:
    ws, q = _bench(next(p for p in BENCH if p.stem == "sparse_1"))
    before, route = shortest_path(ws, q)
    mesh = navigation_mesh(ws)
    mid = route[len(route) // 2] if len(route) > 2 else (q.start + q.goal) / 2
    zid = ws.add_zone((tuple(mid), 6.0))
    assert navigation_mesh(ws) is not mesh
    blocked, route = shortest_path(ws, q)
    assert blocked > before
    assert ws.path_violations(route) == []
    assert shortest_path(ws, q, margin=False)[0] == pytest.approx(
        visibility_optimum(ws, q)[0], rel=REL
    )
    ws.remove_zone(zid)
    assert shortest_path(ws, q)[0] == pytest.approx(before, rel=1e-12)


def test_a_full_planner(tmp_path: Path) -> None:
    ws, q = _bench(BENCH[0])
    r = Planner("shortest").plan(ws, start=q.start, goal=q.goal)
    assert r.success and r.search.iterations == 1
    assert r.raw.length_m == pytest.approx(shortest_path(ws, q)[0], rel=1e-12)
    # Only fitting the corners to the vehicle's cut lengthens it (SmoothingOptions).
    assert r.smoothed.length_m <= SmoothingOptions().cut_length_ratio * r.raw.length_m + 1e-9
    tree = r.search.tree
    assert np.array_equal(tree.nodes, r.raw_path) and tree.parents[0] == -1
    assert tree.costs[-1] == pytest.approx(r.raw.length_m)
    assert r.mission_items()


def test_bench_on_scale_maps_takes_its_optimum_from_it(tmp_path: Path) -> None:
    maps = tmp_path / "maps"
    maps.mkdir()
    doc = scale.city(8, SEED, name="city_8")
    (maps / "city_8.json").write_text(json.dumps(doc))
    out = tmp_path / "bench"
    argv = ["bench", "--maps", str(maps), "--runs", "1", "--planners", "shortest,rrt-star"]
    assert main([*argv, "--out", str(out), "--no-progress", "--no-ompl"]) == 0
    with (out / "runs.csv").open() as f:
        rows = {r["planner"]: r for r in csv.DictReader(f)}
    ws, q = _city(8)
    optimum = float(rows["shortest"]["optimum_length"])
    assert optimum == pytest.approx(shortest_path(ws, q, margin=False)[0], rel=1e-12)
    assert 1.0 <= float(rows["shortest"]["length_ratio"]) <= 1.001


def test_cli_says_when_no_path_exists(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    wall = {
        "frame": "local",
        "name": "wall",
        "fence": [[0, 0], [100, 0], [100, 60], [0, 60]],
        "no_fly": [[[40, -5], [60, -5], [60, 65], [40, 65]]],
        "start": [10, 30],
        "goal": [90, 30],
        "clearance_m": 1.0,
    }
    path = tmp_path / "wall.json"
    path.write_text(json.dumps(wall))
    assert main(["plan", str(path), "--planner", "shortest"]) == 1
    err = capsys.readouterr().err
    assert (
        "shortest: the goal cannot be reached from the start" in err and len(err.splitlines()) == 1
    )
