"""Fixtures for the tests against the simulated vehicle: each test gets its own vehicles on free
127.0.0.1 ports, stopped (bounded) at the end."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uav_planner.io import load_mission
from uav_planner.mavlink import items as mi
from uav_planner.mavlink.items import Flavour, MissionItem
from uav_planner.mavlink.wire import item_differences
from uav_planner.mission import Mission
from uav_planner.sim.vehicle import SimConfig, SimVehicle

ROOT = Path(__file__).resolve().parents[1]

MakeSim = Callable[..., SimVehicle]


@pytest.fixture
def make_sim() -> Iterator[MakeSim]:
    """``make_sim(listen="udpin:127.0.0.1:0", **SimConfig fields)`` → a started vehicle."""
    started: list[SimVehicle] = []

    def make(listen: str = "udpin:127.0.0.1:0", **config: Any) -> SimVehicle:
        vehicle = SimVehicle(listen, SimConfig(**config)).start()
        started.append(vehicle)
        return vehicle

    yield make
    for vehicle in started:
        vehicle.stop(timeout_s=2.0)


@pytest.fixture(scope="session")
def sparse_mission() -> Mission:
    return load_mission(ROOT / "missions" / "bench" / "sparse_1.json")


def same_items(a: Sequence[MissionItem], b: Sequence[MissionItem]) -> bool:
    """Whether two item lists match field by field (NaN equal to NaN, floats to float32)."""
    return len(a) == len(b) and all(not item_differences(x, y) for x, y in zip(a, b, strict=True))


def straight_route(mission: Mission, n_waypoints: int, flavour: Flavour) -> list[MissionItem]:
    """Mission items along the straight line home → goal with ``n_waypoints`` waypoints (for
    protocol tests, where the path does not matter)."""
    lat = np.linspace(mission.home[0], mission.goal[0], n_waypoints + 1)
    lon = np.linspace(mission.home[1], mission.goal[1], n_waypoints + 1)
    return mi.route_items(np.c_[lat, lon], mission, flavour=flavour)
