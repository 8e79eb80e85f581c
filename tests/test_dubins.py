"""Dubins paths and the Dubins RRT*.

Known lengths, every word reaching its goal, the shortest against tangent geometry, the arc
check, and the search on a walled map.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import box

from uav_planner.geometry.frames import LOCAL_MAP_ORIGIN, LocalFrame
from uav_planner.geometry.workspace import Workspace
from uav_planner.planning.dubins import (
    SAGITTA_M,
    WORDS,
    _normalise,
    _word,
    dubins_path,
    path_free,
    sample,
    shortest,
    word_length,
)
from uav_planner.planning.dubins_rrt import DubinsOptions, plan_dubins
from uav_planner.planning.samplers import InformedSampler

PI = math.pi


def _angle_diff(a: float, b: float) -> float:
    return abs((a - b + PI) % (2 * PI) - PI)


@pytest.mark.parametrize(
    ("start", "goal", "r", "first", "length"),
    [
        ((0, 0, 0), (10, 0, 0), 1.0, None, 10.0),  # straight ahead (any word, arcs of 0)
        ((0, 0, 0), (0, 2, PI), 1.0, "L", PI),  # half a circle to the left
        ((0, 0, 0), (0, -2, PI), 1.0, "R", PI),  # and to the right
        ((0, 0, 0), (1, 1, PI / 2), 1.0, "L", PI / 2),  # a quarter circle
        ((0, 0, 0), (1, 3, PI / 2), 1.0, "L", PI / 2 + 2),  # a quarter, then 2 straight
        ((0, 0, 0), (50, 50, PI / 2), 50.0, "L", 25 * PI),  # same, metres
        ((0, 0, 0), (4, 2, 0), 1.0, "L", PI / 3 + math.sqrt(12)),  # S-bend: inner tangent at 30°
        ((0, 0, 0), (0, 0, PI), 1.0, None, 7 * PI / 3),  # about-turn on the spot: a CCC word
    ],
)
def test_known_lengths(
    start: tuple[float, float, float],
    goal: tuple[float, float, float],
    r: float,
    first: str | None,
    length: float,
) -> None:
    w, got, poses = dubins_path(start, goal, r)
    assert got == pytest.approx(length, abs=1e-9)
    if first is not None:
        assert w[0] == first
    assert np.allclose(poses[-1, :2], goal[:2], atol=1e-9)
    assert _angle_diff(poses[-1, 2], goal[2]) < 1e-9
    # Arc by arc, the sampled poses are one radius from a centre: no kink, no tighter turn.
    step = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    turn = np.array([_angle_diff(a, b) for a, b in zip(poses[:-1, 2], poses[1:, 2], strict=True)])
    arcs = turn > 1e-12
    assert np.all(step[arcs] <= r * turn[arcs] + 1e-9)
    assert np.all(step[arcs] >= 2 * r * np.sin(turn[arcs] / 2) - 1e-9)


def test_every_word_reaches_its_goal() -> None:
    rng = np.random.default_rng(7)
    seen = dict.fromkeys(WORDS, 0)
    for _ in range(600):
        s, g = rng.uniform(-5, 5, 3), rng.uniform(-5, 5, 3)
        r = rng.uniform(0.5, 2.0)
        a, b, d = _normalise(*s, *g, r)  # type: ignore[call-arg]
        for code in range(6):
            t, p, q = _word(code, a, b, d)
            if t < 0:
                continue
            seen[WORDS[code]] += 1
            end = sample(*s, code, t, p, q, r, 1e-3)[-1]  # type: ignore[call-arg]
            assert np.hypot(*(end[:2] - g[:2])) < 1e-9, WORDS[code]
            assert _angle_diff(end[2], g[2]) < 1e-9, WORDS[code]
            assert word_length(code, *s, *g, r) == pytest.approx((t + p + q) * r)  # type: ignore[call-arg]
    assert all(n > 100 for n in seen.values()), seen  # every word was exercised


def _csc_by_tangents(s: np.ndarray, g: np.ndarray, r: float) -> float:
    """Shortest CSC path by circle-tangent geometry (independent of the normalised formulas).

    A turn of direction ``k`` (+1 left) at pose ``(p, θ)`` has its centre at ``p + k·r·n(θ)``,
    ``n(θ) = (−sin θ, cos θ)``. The straight's heading ``h``: along the centre line for two
    turns the same way; ``atan2(v) + k·atan2(2r, L)`` with ``L = √(d² − 4r²)`` for opposite ones.
    """

    def n(a: float) -> np.ndarray:
        return np.array([-math.sin(a), math.cos(a)])

    best = math.inf
    for ks in (1, -1):
        cs = s[:2] + ks * r * n(s[2])
        for kg in (1, -1):
            cg = g[:2] + kg * r * n(g[2])
            v = cg - cs
            d = float(np.hypot(*v))
            if ks == kg:
                h, straight = math.atan2(v[1], v[0]), d
            elif d >= 2 * r:
                straight = math.sqrt(d * d - 4 * r * r)
                h = math.atan2(v[1], v[0]) + ks * math.atan2(2 * r, straight)
            else:
                continue
            arc1 = ((h - s[2]) * ks) % (2 * PI)
            arc2 = ((g[2] - h) * kg) % (2 * PI)
            best = min(best, r * (arc1 + arc2) + straight)
    return best


def test_shortest_matches_tangent_geometry_when_far() -> None:
    rng = np.random.default_rng(3)
    for _ in range(300):
        r = rng.uniform(10, 100)
        s = np.array([0.0, 0.0, rng.uniform(0, 2 * PI)])
        ang, dist = rng.uniform(0, 2 * PI), rng.uniform(4.5 * r, 20 * r)  # no CCC beyond 4r
        g = np.array([dist * math.cos(ang), dist * math.sin(ang), rng.uniform(0, 2 * PI)])
        code, *_, length = shortest(*s, *g, r)  # type: ignore[call-arg]
        assert WORDS[code][1] == "S"
        assert length == pytest.approx(_csc_by_tangents(s, g, r), rel=1e-9)


def test_mirror_swaps_left_and_right() -> None:
    rng = np.random.default_rng(5)
    for _ in range(200):
        s, g, r = rng.uniform(-5, 5, 3), rng.uniform(-5, 5, 3), 1.3
        code, *_, length = shortest(*s, *g, r)  # type: ignore[call-arg]
        ms = (s[0], -s[1], -s[2])
        mg = (g[0], -g[1], -g[2])
        mcode, *_, mlength = shortest(*ms, *mg, r)
        assert mlength == pytest.approx(length, abs=1e-9)
        swap = WORDS[code].translate(str.maketrans("LR", "RL"))
        assert WORDS[mcode] == swap or mlength == pytest.approx(
            word_length(WORDS.index(swap), *ms, *mg, r), abs=1e-9
        )


def test_sampled_chords_stay_within_the_sagitta() -> None:
    r = 80.0
    _, _, poses = dubins_path((0, 0, 0), (0, 2 * r, PI), r)  # half a circle, centre (0, r)
    mid = (poses[:-1, :2] + poses[1:, :2]) / 2
    gap = r - np.hypot(mid[:, 0], mid[:, 1] - r)
    assert gap.max() <= SAGITTA_M + 1e-12
    assert gap.max() > SAGITTA_M / 2  # the chords are as long as the bound allows


def _walls(clearance: float = 5.0) -> Workspace:
    zones = [box(800, 0, 1000, 800), box(1300, 400, 1500, 1200)]
    return Workspace(
        LocalFrame(*LOCAL_MAP_ORIGIN), box(0, 0, 2000, 1200), zones, clearance, geographic=False
    )


def test_arc_check_sees_a_zone_only_the_arc_enters() -> None:
    ws = _walls()
    # A left half circle of radius 100 from (700, 850) heading east bulges north to y = 1050,
    # clear of the walls; the same circle to the right dips to y = 650 over the first wall.
    r = 100.0
    code, t, p, q, _ = shortest(700, 850, 0.0, 700, 1050, PI, r)
    assert path_free(ws.grid, 700, 850, 0.0, code, t, p, q, r, SAGITTA_M)
    code, t, p, q, _ = shortest(700, 850, 0.0, 700, 650, PI, r)
    assert WORDS[code] == "RSR"
    assert not path_free(ws.grid, 700, 850, 0.0, code, t, p, q, r, SAGITTA_M)
    # The chord between the ends (both free) does not see the wall the arc crosses.
    assert ws.segments_free([[700, 850]], [[700, 650]])[0] == (
        ws.points_free([[700, 650]])[0] and ws.points_free([[700, 850]])[0]
    )


def test_rrt_finds_a_free_curvature_bounded_route() -> None:
    ws = _walls()
    start, goal = np.array([200.0, 200.0]), np.array([1800.0, 200.0])
    r = 85.0
    route = plan_dubins(
        ws.grid,
        start,
        goal,
        r,
        InformedSampler(ws, ws.query(start, goal)),
        np.random.default_rng(0),
        start_heading=0.0,
        options=DubinsOptions(time_s=5.0, iterations=3000),
    )
    assert route.solved
    assert np.allclose(route.poses[0], [200, 200, 0])
    assert np.allclose(route.poses[-1, :2], goal)
    # The pieces join: each ends where the next pose is, at its heading.
    for pose, nxt, (code, t, p, q) in zip(
        route.poses[:-1], route.poses[1:], route.pieces, strict=True
    ):
        end = sample(*pose, int(code), t, p, q, r, 1.0)[-1]  # type: ignore[call-arg]
        assert np.hypot(*(end[:2] - nxt[:2])) < 1e-6
        assert _angle_diff(end[2], nxt[2]) < 1e-6
    line = route.polyline()
    assert ws.path_violations(line[:, :2]) == []
    # Around both walls: longer than the straight line and the first route found is no better.
    assert 1600 < route.length_m <= route.first_length_m
    assert route.length_m == pytest.approx(
        float(np.hypot(*np.diff(line[:, :2], axis=0).T).sum()), rel=1e-3
    )


def test_rrt_reports_no_route_when_walled_off() -> None:
    zones = [box(900, -10, 1000, 1210)]  # a wall across the whole fence
    ws = Workspace(
        LocalFrame(*LOCAL_MAP_ORIGIN), box(0, 0, 2000, 1200), zones, 5.0, geographic=False
    )
    start, goal = np.array([200.0, 600.0]), np.array([1800.0, 600.0])
    route = plan_dubins(
        ws.grid,
        start,
        goal,
        70.0,
        InformedSampler(ws, ws.query(start, goal)),
        np.random.default_rng(0),
        options=DubinsOptions(time_s=5.0, iterations=500),
    )
    assert not route.solved
    assert route.iterations == 500
    assert route.length_m == math.inf
