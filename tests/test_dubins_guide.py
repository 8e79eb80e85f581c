"""The Dubins RRT* guided by a 2D route: its seed poses, its corridor, and what it buys.

A serpentine map (four walls, gaps at alternate ends) where the exact planner's shortest route
winds through every gap: with the same number of samples, the search guided by it finds a
route and the unguided one does not.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import box

from uav_planner.geometry.frames import LOCAL_MAP_ORIGIN, LocalFrame
from uav_planner.geometry.workspace import Workspace
from uav_planner.planning.dubins_rrt import (
    DubinsOptions,
    corridor_poses,
    guide_poses,
    plan_dubins,
)
from uav_planner.planning.fixed_wing import FixedWingOptions, plan_leg_fixed_wing
from uav_planner.planning.samplers import InformedSampler
from uav_planner.planning.shortest import shortest_path
from uav_planner.vehicle import Airframe, Firmware


def _serpentine() -> Workspace:
    walls = [
        box(x, 0 if k % 2 == 0 else 200, x + 40, 1600 if k % 2 == 0 else 1800)
        for k, x in enumerate((700, 1400, 2100, 2800))
    ]
    return Workspace(
        LocalFrame(*LOCAL_MAP_ORIGIN), box(0, 0, 3600, 1800), walls, 5.0, geographic=False
    )


START, GOAL = np.array([300.0, 900.0]), np.array([3300.0, 900.0])


def test_guide_poses_pass_outside_each_corner_along_its_bisector() -> None:
    route = np.array([[0.0, 0.0], [1000.0, 0.0], [1000.0, 1000.0]])  # a left turn round (1000, 0)
    poses = guide_poses(route, 50.0, 300.0)
    corner = poses[np.argmin(np.hypot(*(poses[:, :2] - [1000.0, 0.0]).T))]
    # 5 m (a tenth of the radius) outside the corner, to the south-east, heading north-east.
    assert corner[:2] == pytest.approx([1000 + 5 / math.sqrt(2), -5 / math.sqrt(2)])
    assert corner[2] == pytest.approx(math.pi / 4)
    # Neither end is a pose; the straights are cut at most 300 m apart, headings along them.
    gaps = np.hypot(*np.diff(np.vstack([route[:1], poses[:, :2], route[-1:]]), axis=0).T)
    assert gaps.max() <= 300.0 + 1e-9
    assert len(poses) == 3 + 1 + 3
    assert poses[0, 2] == pytest.approx(0.0, abs=1e-2)
    assert poses[-1, 2] == pytest.approx(math.pi / 2, abs=1e-2)


def test_guide_poses_pass_over_the_vertices_of_a_rounded_edge() -> None:
    route = np.array([[0.0, 0.0], [500.0, 0.0], [510.0, 2.0], [520.0, 6.0], [1000.0, 200.0]])
    poses = guide_poses(route, 80.0, 1000.0)
    assert len(poses) == 1  # the corner 500 m on; its neighbours 10 and 20 m away are skipped


def test_corridor_poses_are_free_near_the_route_and_head_along_it() -> None:
    ws = _serpentine()
    _, route = shortest_path(ws, ws.query(START, GOAL))
    poses = corridor_poses(ws.grid, route, 400, 100.0, 0.2, np.random.default_rng(3))
    assert len(poses) == 400
    assert ws.points_free(poses[:, :2]).all()
    from shapely.geometry import LineString, Point

    line = LineString(route)
    assert max(line.distance(Point(p)) for p in poses[:, :2]) <= 100.0 + 1e-6
    # Headings: the route's direction at the nearest point, give or take the spread.
    errs = []
    for x, y, th in poses:
        s = line.project(Point(x, y))
        a, b = line.interpolate(max(s - 1, 0)), line.interpolate(min(s + 1, line.length))
        want = math.atan2(b.y - a.y, b.x - a.x)
        errs.append(abs((th - want + math.pi) % (2 * math.pi) - math.pi))
    assert np.median(errs) < 0.3


def _search(ws: Workspace, guide: np.ndarray | None) -> object:
    return plan_dubins(
        ws.grid,
        START,
        GOAL,
        60.0,
        InformedSampler(ws, ws.query(START, GOAL)),
        np.random.default_rng(0),
        start_heading=0.0,
        options=DubinsOptions(time_s=60.0, iterations=200),
        guide=guide,
    )


def test_the_guide_finds_a_route_through_the_gaps_the_same_samples_miss_without_it() -> None:
    ws = _serpentine()
    length, route = shortest_path(ws, ws.query(START, GOAL))
    guided = _search(ws, route)
    plain = _search(ws, None)
    assert guided.solved and not plain.solved  # type: ignore[attr-defined]
    assert guided.iterations <= 200  # type: ignore[attr-defined]
    line = guided.polyline()[:, :2]  # type: ignore[attr-defined]
    assert ws.path_violations(line) == []
    # Curvature-bounded, so longer than the exact route, but not by much.
    assert length < guided.length_m < 1.15 * length  # type: ignore[attr-defined]


@pytest.mark.parametrize("firmware", [Firmware.ARDUPLANE, Firmware.PX4])
def test_a_guided_leg_is_flown_clear_by_both_firmwares(firmware: Firmware) -> None:
    ws = _serpentine()
    af = Airframe(firmware=firmware, cruise_m_s=18.0, max_bank_deg=30.0)
    leg = plan_leg_fixed_wing(
        ws,
        START,
        0.0,
        GOAL,
        af,
        FixedWingOptions(search=DubinsOptions(time_s=60.0, iterations=400)),
    )
    assert leg.ok
    assert ws.path_violations(leg.track.xy) == []


def test_bad_guide_options_are_refused() -> None:
    with pytest.raises(ValueError, match="guide share"):
        DubinsOptions(guide_share=1.5)
    with pytest.raises(ValueError, match="guide width"):
        DubinsOptions(guide_width_radii=0.0)


def test_a_margin_that_closes_the_only_gap_is_passed_over_without_a_search() -> None:
    # One wall across the map with an 8 m gap: a 5 m track margin closes it, 2.5 m does not.
    walls = [box(1500, 0, 1540, 896), box(1500, 904, 1540, 1800)]
    ws = Workspace(
        LocalFrame(*LOCAL_MAP_ORIGIN), box(0, 0, 3000, 1800), walls, 0.0, geographic=False
    )
    af = Airframe(cruise_m_s=18.0, max_bank_deg=30.0)
    opts = FixedWingOptions(attempts=1)  # one search: it must not go to the closed margin
    leg = plan_leg_fixed_wing(ws, (300.0, 900.0), 0.0, (2700.0, 900.0), af, opts)
    assert leg.ok
    assert leg.attempts == 1
    assert leg.margin_m == pytest.approx(2.5)
    # Without the guide the 5 m margin gets the one search, finds nothing, and none is left.
    blind = plan_leg_fixed_wing(
        ws, (300.0, 900.0), 0.0, (2700.0, 900.0), af, FixedWingOptions(attempts=1, guide=False)
    )
    assert not blind.route.solved
    assert blind.attempts == 1
