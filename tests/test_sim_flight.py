"""The flight check: a streamed track against the free space it was planned in."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from uav_planner.geometry.workspace import Workspace
from uav_planner.io import load_mission
from uav_planner.mavlink.client import FlightLog
from uav_planner.sim.flight import check_flight


@pytest.fixture
def square_ws(tmp_path: Path) -> Workspace:
    """A 100 m square fence with one 20 m square zone in the middle, no clearance."""
    doc = {
        "name": "square",
        "frame": "local",
        "fence": [[0, 0], [100, 0], [100, 100], [0, 100]],
        "no_fly": [[[40, 40], [60, 40], [60, 60], [40, 60]]],
        "start": [5, 5],
        "goal": [90, 90],
        "altitude_m": 30.0,
        "clearance_m": 0.0,
    }
    path = tmp_path / "square.json"
    path.write_text(json.dumps(doc))
    return Workspace.from_mission(load_mission(path))


def _flight(ws: Workspace, track_m: list[list[float]]) -> FlightLog:
    latlon = ws.frame.to_geo(np.array(track_m, dtype=float))
    alt = np.full((len(track_m), 1), 30.0)
    return FlightLog(np.hstack([latlon, alt]), (1, 2, 3))


def test_a_track_inside_the_free_space_passes(square_ws: Workspace) -> None:
    check = check_flight(_flight(square_ws, [[5, 5], [5, 95], [95, 95]]), square_ws)
    assert check.ok and check.violations == ()
    assert check.track.shape == (3, 2)
    assert np.allclose(check.track, [[5, 5], [5, 95], [95, 95]], atol=1e-6)
    assert check.flown_m == pytest.approx(180.0, abs=1e-6)
    assert check.reached == (1, 2, 3)


def test_a_track_through_a_zone_fails_naming_the_leg(square_ws: Workspace) -> None:
    track = [[5.0, 5.0], [20.0, 20.0], [80.0, 80.0], [90.0, 90.0], [95.0, 60.0]]
    check = check_flight(_flight(square_ws, track), square_ws)
    assert not check.ok
    assert check.violations == (1,)  # (20, 20) → (80, 80) crosses the zone
    assert check.flown_m == pytest.approx(np.hypot(*np.diff(track, axis=0).T).sum(), abs=1e-6)


def test_a_track_that_leaves_the_fence_fails(square_ws: Workspace) -> None:
    check = check_flight(_flight(square_ws, [[5, 5], [5, 95], [5, 120], [20, 95]]), square_ws)
    assert check.violations == (1, 2)
