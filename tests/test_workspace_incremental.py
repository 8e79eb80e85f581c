"""The environment apart from the query: many queries on one workspace, zones edited in place.

Zones added and removed incrementally give the same answers as a full rebuild.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Polygon

from uav_planner.bench import scale
from uav_planner.errors import MissionError
from uav_planner.geometry.workspace import Workspace
from uav_planner.geometry.zones import Zone
from uav_planner.io import load_mission
from uav_planner.mission import Mission
from uav_planner.planning.planners import Planner

ROOT = Path(__file__).resolve().parents[1]


def _rebuilt(ws: Workspace) -> Workspace:
    return Workspace.from_local(ws.fence, ws.no_fly, clearance_m=ws.clearance_m, frame=ws.frame)


def _assert_same_space(ws: Workspace, ref: Workspace, seed: int) -> None:
    """Same free space (both clearances), same point and segment answers as a full rebuild."""
    for ours, theirs in ((ws.free, ref.free), (ws.planning_free, ref.planning_free)):
        assert ours.symmetric_difference(theirs).area < 1e-6
    assert ws.free_area == pytest.approx(ref.free_area, abs=1e-6)
    assert ws.bounds == pytest.approx(ref.bounds)
    rng = np.random.default_rng(seed)
    lo, hi = np.array(ws.fence.bounds[:2]) - 10, np.array(ws.fence.bounds[2:]) + 10
    p = rng.uniform(lo, hi, (20_000, 2))
    assert np.array_equal(ws.points_free(p), ref.points_free(p))
    a = rng.uniform(lo, hi, (10_000, 2))
    b = a + rng.normal(0, 30, (10_000, 2))
    ours_s, ref_s = ws.segments_free(a, b), ref.segments_free(a, b)
    assert 0.05 < ours_s.mean() < 0.95
    assert np.array_equal(ours_s, ref_s)
    # And shapely agrees with both (the grid is exact).
    lines = [LineString([u, v]) for u, v in zip(a[:2000], b[:2000], strict=True)]
    assert np.array_equal(ours_s[:2000], shapely.covers(ref.planning_free, lines))
    legs = np.stack([a[:300], b[:300]], 1)
    for leg in legs:
        assert ws.path_violations(leg) == ref.path_violations(leg)


@pytest.mark.parametrize("clearance", [0.0, 2.0])
def test_added_and_removed_zones_equal_a_full_rebuild(
    dense_mission: Mission, clearance: float
) -> None:
    ws = Workspace.from_mission(replace(dense_mission, clearance_m=clearance))
    original = _rebuilt(ws)
    first = ws.no_fly[0]
    cx, cy = first.centroid.x, first.centroid.y
    added: list[Zone] = [
        shapely.box(cx - 2, cy - 2, cx + 30, cy + 4),  # overlaps zone 0 and maybe its neighbours
        shapely.box(-5, 100, 8, 120),  # crosses the fence's edge
        ((112.0, 112.0), 9.0),  # a circle
        Polygon([(150, 20), (175, 22), (160, 40), (170, 26)]),  # concave, somewhere
        shapely.box(0.5, 0.5, 6, 6),  # in the corner, touching nothing but the fence margin
        shapely.box(300, 300, 320, 320),  # wholly outside the fence
    ]
    ids = []
    for k, zone in enumerate(added):
        ids.append(ws.add_zone(zone))
        _assert_same_space(ws, _rebuilt(ws), seed=k)
    assert len(ws.zones) == len(dense_mission.no_fly) + len(added)
    # Remove in another order, including an original zone that joined a component.
    for k, zid in enumerate([ids[0], 0, ids[3], ids[1]]):
        ws.remove_zone(zid)
        _assert_same_space(ws, _rebuilt(ws), seed=100 + k)
    for zid in (ids[2], ids[4], ids[5]):
        ws.remove_zone(zid)
    ws.add_zone(first)  # zone 0 back, under a new id
    _assert_same_space(ws, original, seed=200)


def test_many_zones_joined_and_split() -> None:
    """A chain of touching squares becomes one component; taking out its middle splits it."""
    ws = Workspace.from_local(shapely.box(0, 0, 200, 200), clearance_m=1.0)
    ids = [ws.add_zone(shapely.box(20 + 10 * i, 90, 29 + 10 * i, 110)) for i in range(12)]
    _assert_same_space(ws, _rebuilt(ws), seed=1)
    ws.remove_zone(ids[6])
    _assert_same_space(ws, _rebuilt(ws), seed=2)
    assert ws.points_free([[85.5, 100.0]])[0] is np.True_  # the gap where the middle one was
    # A ring of zones: its courtyard stays free.
    for i in range(8):
        a = i * np.pi / 4
        ws.add_zone(((100 + 40 * np.cos(a), 40 + 25 * np.sin(a)), 12.0))
    _assert_same_space(ws, _rebuilt(ws), seed=3)


def test_bad_zones_are_refused(dense_ws: Workspace) -> None:
    ws = Workspace.from_local(shapely.box(0, 0, 50, 50))
    with pytest.raises(MissionError, match="circle needs"):
        ws.add_zone(((10.0, 10.0), -1.0))
    with pytest.raises(MissionError, match="no such zone"):
        ws.remove_zone(99)
    with pytest.raises(MissionError, match="no free space"):
        ws.add_zone(shapely.box(-10, -10, 60, 60))
    assert ws.zones == {} and ws.points_free([[25, 25]])[0]


def test_many_queries_on_one_workspace_plan_as_their_missions(dense_mission: Mission) -> None:
    ws = Workspace.from_mission(dense_mission)
    planner = Planner("informed-rrt-star", iterations=1500, seed=0)
    rng = np.random.default_rng(4)
    free: list[np.ndarray] = []
    while len(free) < 8:
        p = rng.uniform(5, 219, 2)
        if ws.points_free(p[None])[0]:
            free.append(p)
    version = ws.version
    for start, goal in zip(free[::2], free[1::2], strict=True):
        a = planner.plan(ws, start=start, goal=goal)
        lat_lon = ws.frame.to_geo(np.stack([start, goal]))
        mission = replace(dense_mission, home=tuple(lat_lon[0]), goal=tuple(lat_lon[1]))
        b = planner.plan(mission)
        assert a.query.start == pytest.approx(b.query.start, abs=1e-6)
        assert a.success == b.success
        if a.success:
            assert a.raw.length_m == pytest.approx(b.raw.length_m, rel=1e-6)
            assert a.workspace.path_violations(a.smoothed_path) == []
    assert ws.version == version  # queries never change the environment


def test_replanning_after_a_zone_is_added_avoids_it(
    dense_ws: Workspace, dense_mission: Mission
) -> None:
    planner = Planner("rrt-star", iterations=3000, seed=0)
    q = dense_ws.mission_query(dense_mission)
    ws = _rebuilt(dense_ws)
    before = planner.plan(ws, start=q.start, goal=q.goal)
    assert before.success
    # A zone on the middle of the route found (small: dense_1's corridors are narrow).
    mid = before.smoothed_path[len(before.smoothed_path) // 2]
    zid = ws.add_zone((tuple(mid), 2.0))
    assert ws.path_violations(before.smoothed_path)
    after = planner.plan(ws, start=q.start, goal=q.goal)
    assert after.success and ws.path_violations(after.smoothed_path) == []
    # The route's mission carries the new zone for the fence upload.
    assert len(after.mission.no_fly_circles) == 1 and zid in ws.zones


def test_endpoint_errors_speak_the_users_terms() -> None:
    mission = load_mission(ROOT / "missions" / "default.plan")
    ws = Workspace.from_mission(mission)
    inside = ws.no_fly[0].representative_point()
    with pytest.raises(MissionError, match=r"goal \(\d+\.\d{7}, -?\d+\.\d{7}\) is inside no-fly"):
        ws.query(ws.frame.point_to_local(mission.home), (inside.x, inside.y))
    local = Workspace.from_local(shapely.box(0, 0, 100, 100), [shapely.box(40, 40, 60, 60)])
    with pytest.raises(MissionError, match=r"start \(50\.00, 50\.00\) m is inside no-fly zone 0"):
        local.query((50, 50), (90, 90))
    with pytest.raises(MissionError, match=r"goal \(150\.00, 50\.00\) m is outside the fence"):
        local.query((10, 10), (150, 50))


def test_a_zone_far_larger_than_the_fence_is_indexed_in_bounded_cells() -> None:
    """A 100 km zone around a 100 m fence: once hashed into 10¹⁰ cells (the fuzz sweep's hang)."""
    from uav_planner.geometry.freespace import BoxIndex

    index = BoxIndex(1.0)
    index.insert(1, (-50_000.0, -50_000.0, 50_000.0, 50_000.0))
    index.insert(2, (10.0, 10.0, 12.0, 12.0))
    assert sum(len(v) for v in index._cells.values()) <= BoxIndex.MAX_CELLS
    assert index.query((11.0, 11.0, 11.5, 11.5)) == {1, 2}
    assert index.query((-60_000.0, -60_000.0, 60_000.0, 60_000.0)) == {1, 2}
    index.remove(1)
    assert index.query((0.0, 0.0, 100.0, 100.0)) == {2}
    ring = Polygon([(-40_000, -40_000), (40_000, -40_000), (40_000, 40_000), (-40_000, 30)])
    ws = Workspace.from_local(shapely.box(0, 0, 100, 100), [shapely.box(40, 40, 60, 60)])
    zid = ws.add_zone(ring.difference(shapely.box(-10, -10, 110, 110)))
    _assert_same_space(ws, _rebuilt(ws), seed=5)
    ws.remove_zone(zid)


def test_zones_edited_on_a_city_equal_a_full_rebuild() -> None:
    """On a city of 8 × 8 blocks: zones across streets, over buildings and a building removed."""
    doc = scale.city(8, scale.SCALE_SEED_BASE + 77)
    ws = Workspace.from_local(
        Polygon(doc["fence"]), [Polygon(z) for z in doc["no_fly"]], clearance_m=doc["clearance_m"]
    )
    side = float(ws.fence.bounds[2])
    added: list[Zone] = [
        shapely.box(0.2 * side, 0.3 * side, 0.6 * side, 0.3 * side + 4),  # across streets
        ((0.5 * side, 0.5 * side), 25.0),  # a circle over several buildings
        shapely.box(side - 30, side - 30, side + 20, side + 20),  # over the fence's corner
    ]
    ids = [ws.add_zone(zone) for zone in added]
    _assert_same_space(ws, _rebuilt(ws), seed=300)
    for zid in (ids[1], 5, 17):  # the circle, then two of the city's own buildings
        ws.remove_zone(zid)
    _assert_same_space(ws, _rebuilt(ws), seed=301)


def test_add_zone_does_not_revisit_every_zone(monkeypatch: pytest.MonkeyPatch) -> None:
    """The free area is kept per component: adding zone 301 measures a handful of shapes."""
    from shapely.geometry.base import BaseGeometry

    blocks = [
        shapely.box(40 * i + 5, 40 * j + 5, 40 * i + 15, 40 * j + 15)
        for i in range(20)
        for j in range(15)
    ]
    ws = Workspace.from_local(shapely.box(0, 0, 800, 800), blocks, clearance_m=1.0)
    measured: list[BaseGeometry] = []
    area = BaseGeometry.area

    def counted(g: BaseGeometry) -> float:
        measured.append(g)
        value: float = area.fget(g)
        return value

    monkeypatch.setattr(BaseGeometry, "area", property(counted))
    zid = ws.add_zone(shapely.box(700, 700, 710, 710))
    assert len(measured) <= 4, len(measured)
    ws.remove_zone(zid)
    rebuilt = Workspace.from_local(shapely.box(0, 0, 800, 800), blocks, clearance_m=1.0)
    monkeypatch.setattr(BaseGeometry, "area", area)
    assert ws.free_area == pytest.approx(rebuilt.free_area, rel=1e-12)
