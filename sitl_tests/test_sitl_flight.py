"""A simulated flight of a route never leaves the fence nor enters a no-fly zone.

The route has straight legs; the check is on the positions the vehicle streams.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from sitl_helpers import MakeSim, held_as_sent

from uav_planner.geometry.workspace import Query, Workspace
from uav_planner.items import RouteStyle, fence_items, route_items
from uav_planner.mavlink.discovery import connect
from uav_planner.mission import FinalAction, Flavour, Mission

MARGIN_M = 1.0
"""Extra clearance of the hand-made route, so that rounding positions to 1e-7° (about 1 cm) in
GLOBAL_POSITION_INT cannot take a streamed point across a boundary."""


def free_route(ws: Workspace, query: Query) -> NDArray[np.float64]:
    """A short route start → via → goal (or start → via → via → goal), local metres.

    Found on a 4 m grid, its legs free with ``MARGIN_M`` to spare.
    """
    safe = Workspace.from_local(
        ws.fence, ws.no_fly, clearance_m=ws.clearance_m + MARGIN_M, frame=ws.frame
    )
    start, goal = query.start, query.goal
    xmin, ymin, xmax, ymax = safe.bounds
    gx, gy = np.meshgrid(np.arange(xmin, xmax, 4.0), np.arange(ymin, ymax, 4.0))
    grid = np.c_[gx.ravel(), gy.ravel()]
    grid = grid[safe.points_free(grid)]
    a, b = np.broadcast_to(start, grid.shape), np.broadcast_to(goal, grid.shape)
    from_start = safe.segments_free(a, grid)
    to_goal = safe.segments_free(grid, b)
    both = from_start & to_goal
    if both.any():
        cost = np.hypot(*(grid - start).T) + np.hypot(*(grid - goal).T)
        k = int(np.argmin(np.where(both, cost, np.inf)))
        return np.array([start, grid[k], goal])
    p, q = grid[from_start], grid[to_goal]
    i, j = np.meshgrid(np.arange(len(p)), np.arange(len(q)), indexing="ij")
    ok = safe.segments_free(p[i.ravel()], q[j.ravel()])
    cost = (
        np.hypot(*(p[i.ravel()] - start).T)
        + np.hypot(*(p[i.ravel()] - q[j.ravel()]).T)
        + np.hypot(*(q[j.ravel()] - goal).T)
    )
    k = int(np.argmin(np.where(ok, cost, np.inf)))
    assert ok[k], "no free route with two via points"
    return np.array([start, p[i.ravel()[k]], q[j.ravel()[k]], goal])


def test_flight_stays_in_free_space(make_sim: MakeSim, sparse_mission: Mission) -> None:
    ws = Workspace.from_mission(sparse_mission)
    q = ws.mission_query(sparse_mission)
    assert not ws.segments_free([q.start], [q.goal])[0]  # the straight line is blocked
    route = free_route(ws, q)
    ws.check_route(route)
    waypoints = ws.frame.to_geo(route)
    items = route_items(
        waypoints,
        sparse_mission,
        style=RouteStyle(final_action=FinalAction.LAND, flavour=Flavour.ARDUPILOT),
    )
    home = (*sparse_mission.home, sparse_mission.home_amsl_m)
    # Acceptance radius 0: the vehicle flies through each via point instead of turning early.
    sim = make_sim(
        home=home,
        speed_m_s=12.0,
        climb_m_s=6.0,
        acceptance_radius_m=0.0,
        time_scale=40.0,
        position_rate_hz=50.0,
    )
    with connect(sim.client_url, timeout_s=3) as vehicle:
        vehicle.upload(items)
        vehicle.upload(fence_items(sparse_mission))
        vehicle.arm()
        vehicle.start_mission()
        flight = vehicle.follow(len(items) - 1, timeout_s=8.0)
    assert held_as_sent(sim.items(0), items, Flavour.ARDUPILOT)
    assert flight.reached == tuple(range(1, len(items)))
    xy = ws.frame.to_local(flight.positions[:, :2])
    assert len(xy) > 20
    assert ws.points_free(xy).all()
    assert ws.path_violations(xy) == []  # every streamed leg, corners included
    assert (flight.positions[:, 2] >= -1e-3).all() and flight.positions[:, 2].max() > 29.0
    # The track passes through every via point (streamed at each waypoint).
    for p in route[1:-1]:
        assert np.min(np.hypot(*(xy - p).T)) < 0.05
    assert np.hypot(*(xy[-1] - route[-1])) < 0.05


def test_the_check_catches_a_route_through_a_zone(
    make_sim: MakeSim, sparse_mission: Mission
) -> None:
    """The same check on a flight of the blocked straight line finds the violation."""
    ws = Workspace.from_mission(sparse_mission)
    items = route_items(
        [sparse_mission.home, sparse_mission.goal],
        sparse_mission,
        style=RouteStyle(flavour=Flavour.PX4),
    )
    home = (*sparse_mission.home, sparse_mission.home_amsl_m)
    sim = make_sim(
        flavour=Flavour.PX4,
        home=home,
        speed_m_s=12.0,
        climb_m_s=6.0,
        time_scale=40.0,
        position_rate_hz=50.0,
    )
    with connect(sim.client_url, timeout_s=3) as vehicle:
        vehicle.upload(items)
        vehicle.arm()
        vehicle.start_mission()
        flight = vehicle.follow(len(items) - 1, timeout_s=8.0)
    assert flight.reached == tuple(range(len(items)))
    xy = ws.frame.to_local(flight.positions[:, :2])
    assert not ws.points_free(xy).all() or ws.path_violations(xy)
