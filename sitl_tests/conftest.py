"""Fixtures for the tests against the simulated vehicle.

Each test gets its own vehicles on free 127.0.0.1 ports, stopped (bounded) at the end.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from sitl_helpers import ROOT, MakeSim

from uav_planner.io import load_mission
from uav_planner.mission import Mission
from uav_planner.sim.vehicle import SimConfig, SimVehicle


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
