"""Shared fixtures: benchmark maps and their workspaces."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

from uav_planner.geometry.workspace import Query, Workspace
from uav_planner.io import load_mission
from uav_planner.mission import Mission

# pymavlink's mavwp (the WPL oracle) and MAVProxy's modules build messages from the dialect mavutil
# loads for the process: MAVLink 2, as MAVProxy itself selects. The package needs nothing of it.
os.environ.setdefault("MAVLINK20", "1")

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "missions" / "bench"

# Property tests are reproducible (a fixed derandomised search, no example database) and bounded:
# no per-example deadline on a shared machine, few enough examples to take seconds per test.
settings.register_profile("uav", derandomize=True, database=None, deadline=None, max_examples=50)
settings.load_profile("uav")


@pytest.fixture(scope="session")
def dense_mission() -> Mission:
    return load_mission(BENCH / "dense_1.json")


@pytest.fixture(scope="session")
def dense_ws(dense_mission: Mission) -> Workspace:
    return Workspace.from_mission(dense_mission)


@pytest.fixture(scope="session")
def dense_query(dense_ws: Workspace, dense_mission: Mission) -> Query:
    return dense_ws.mission_query(dense_mission)
