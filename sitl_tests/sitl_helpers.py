"""Helpers shared by the tests against the simulated vehicle (fixtures are in conftest.py)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from uav_planner.items import RouteStyle, route_items
from uav_planner.mavlink.client import FlightLog
from uav_planner.mavlink.discovery import connect
from uav_planner.mavlink.readback import readback_differences
from uav_planner.mavlink.transport import MemoryLink
from uav_planner.mavlink.upload import upload_mission
from uav_planner.mavlink.wire import item_differences
from uav_planner.mission import Flavour, Mission, MissionItem
from uav_planner.sim.vehicle import SimVehicle

ROOT = Path(__file__).resolve().parents[1]

MakeSim = Callable[..., SimVehicle]
"""The ``make_sim`` fixture: ``make_sim(listen="udpin:127.0.0.1:0", **SimConfig fields)``."""
MakeMemorySim = Callable[..., tuple[SimVehicle, MemoryLink]]
"""The ``memory_sim`` fixture: ``memory_sim(clock=None, **SimConfig fields)`` → vehicle, link end."""


def same_items(a: Sequence[MissionItem], b: Sequence[MissionItem]) -> bool:
    """Whether two item lists match field by field (NaN equal to NaN, floats to float32)."""
    return len(a) == len(b) and all(not item_differences(x, y) for x, y in zip(a, b, strict=True))


def held_as_sent(
    held: Sequence[MissionItem], sent: Sequence[MissionItem], flavour: Flavour
) -> bool:
    """Whether a vehicle of ``flavour`` holds (or answered) ``sent`` as its autopilot stores it.

    As the upload's verification compares (:func:`readback_differences`): ArduPilot's
    frames, centimetres and kept parameters, PX4's items as sent.
    """
    return len(held) == len(sent) and all(
        not readback_differences(a, b, flavour, k)
        for k, (a, b) in enumerate(zip(sent, held, strict=True))
    )


def straight_route(mission: Mission, n_waypoints: int, flavour: Flavour) -> list[MissionItem]:
    """Mission items along the straight line home → goal with ``n_waypoints`` waypoints.

    For protocol tests, where the path does not matter.
    """
    lat = np.linspace(mission.home[0], mission.goal[0], n_waypoints + 1)
    lon = np.linspace(mission.home[1], mission.goal[1], n_waypoints + 1)
    return route_items(np.c_[lat, lon], mission, style=RouteStyle(flavour=flavour))


def fly_mission(
    make_sim: MakeSim, mission: Mission, flavour: Flavour, home_m: float, timeout_s: float = 30.0
) -> FlightLog:
    """Upload a whole ``mission`` to a fast simulated ``flavour`` vehicle and fly it to its end.

    The vehicle flies at 15 m/s (climbs at 5 m/s) and 1000× real time, streaming positions at
    50 Hz; home is the mission's, at ``home_m`` AMSL. Every wait is bounded by ``timeout_s``.
    """
    sim = make_sim(
        flavour=flavour,
        home=(*mission.home, home_m),
        speed_m_s=15.0,
        climb_m_s=5.0,
        time_scale=1000.0,
        position_rate_hz=50.0,
    )
    offset = flavour.conventions.first_seq
    with connect(sim.client_url, timeout_s=5, target_system=1) as vehicle:
        upload_mission(vehicle, mission, timeout_s=timeout_s)
        vehicle.arm()
        vehicle.start_mission()
        return vehicle.follow(len(mission.entries) - 1 + offset, timeout_s=timeout_s)
