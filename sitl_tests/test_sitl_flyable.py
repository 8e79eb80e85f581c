"""Planned routes as an autopilot flies them, cutting corners within the acceptance radius.

Legs are no shorter than the acceptance radius, and the corners the vehicle cuts (it turns for the
next waypoint within that radius) stay in free space. Every bundled mission and the 15 benchmark maps, each uploaded and flown in the simulated vehicle.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from sitl_helpers import ROOT, MakeSim

from uav_planner.io import load_mission
from uav_planner.mavlink.discovery import connect
from uav_planner.mavlink.upload import upload_plan
from uav_planner.mission import Flavour
from uav_planner.planning.planners import Planner
from uav_planner.sim.flight import check_flight

MAPS = sorted((ROOT / "missions").glob("*.plan")) + sorted(
    (ROOT / "missions" / "bench").glob("*.json")
)
ACCEPTANCE_M = 2.0


@pytest.fixture(scope="module")
def planner() -> Planner:
    return Planner("neural-informed-rrt-star", seed=0)


@pytest.mark.parametrize("path", MAPS, ids=lambda p: p.name)
def test_planned_route_flies_inside_the_clearance(
    path: Path, planner: Planner, make_sim: MakeSim
) -> None:
    mission = load_mission(path)
    result = planner.plan(mission)
    assert result.success
    legs = np.hypot(*np.diff(result.smoothed_path, axis=0).T)
    assert legs.min() >= ACCEPTANCE_M
    # PX4 takes each WAYPOINT's param2; ArduPilot its own 2 m: half the maps fly with each.
    flavour = Flavour.PX4 if MAPS.index(path) % 2 else Flavour.ARDUPILOT
    sim = make_sim(
        flavour=flavour,
        home=(*mission.home, mission.home_amsl_m),
        speed_m_s=20.0,
        acceptance_radius_m=ACCEPTANCE_M,
        time_scale=1000.0,
        position_rate_hz=50.0,
    )
    with connect(sim.client_url, timeout_s=3, target_system=1) as vehicle:
        sent = upload_plan(vehicle, result, fence=False, verify=False)
        vehicle.arm()
        vehicle.start_mission()
        flight = vehicle.follow(sent.counts["mission"] - 1, timeout_s=20.0)
    check = check_flight(flight, result.workspace)
    assert check.ok, f"legs {check.violations} of the flown track leave the free space"
    assert check.reached[-1] == sent.counts["mission"] - 1
