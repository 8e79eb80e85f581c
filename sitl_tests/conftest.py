"""Fixtures for the tests against the simulated vehicle.

Each test gets its own vehicles: on free 127.0.0.1 ports (``make_sim``), stopped (bounded) at the
end, or on in-memory links in fake time (``memory_sim``), for the protocol tests that need no
socket.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from sitl_helpers import ROOT, MakeMemorySim, MakeSim

from uav_planner.io import load_mission
from uav_planner.mavlink.transport import FakeClock, MemoryLink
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


@pytest.fixture
def memory_sim() -> Iterator[MakeMemorySim]:
    """``memory_sim(clock=None, **SimConfig fields)`` → ``(vehicle, ground station's end)``.

    The vehicle runs whenever the end waits; no socket, thread or sleep (:meth:`SimVehicle.in_memory`).
    """
    made: list[SimVehicle] = []

    def make(clock: FakeClock | None = None, **config: Any) -> tuple[SimVehicle, MemoryLink]:
        vehicle, link = SimVehicle.in_memory(SimConfig(**config), clock=clock)
        made.append(vehicle)
        return vehicle, link

    yield make
    for vehicle in made:
        vehicle.stop()


@pytest.fixture(scope="session")
def sparse_mission() -> Mission:
    return load_mission(ROOT / "missions" / "bench" / "sparse_1.json")
