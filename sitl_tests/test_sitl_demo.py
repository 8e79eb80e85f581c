"""The end-to-end demo and a simulated flight of a *planned* route."""

from __future__ import annotations

from pathlib import Path

import pytest
from sitl_helpers import MakeSim

from uav_planner.cli import main
from uav_planner.io import load_mission
from uav_planner.mavlink.discovery import connect
from uav_planner.mavlink.upload import upload_plan
from uav_planner.planning.planners import Planner
from uav_planner.sim.flight import check_flight

ROOT = Path(__file__).resolve().parents[1]


def test_planned_flight_stays_in_free_space(make_sim: MakeSim) -> None:
    mission = load_mission(ROOT / "missions" / "harbour.plan")
    result = Planner("informed-rrt-star", seed=1).plan(mission)
    assert result.success
    sim = make_sim(
        home=(*mission.home, mission.home_amsl_m),
        speed_m_s=20.0,
        time_scale=100.0,
        position_rate_hz=50.0,
    )
    with connect(sim.client_url, timeout_s=3) as vehicle:
        sent = upload_plan(vehicle, result)
        vehicle.arm()
        vehicle.start_mission()
        flight = vehicle.follow(sent.counts["mission"] - 1, timeout_s=20.0)
    check = check_flight(flight, result.workspace)
    assert len(check.track) > 50
    assert check.ok  # fence kept, every no-fly zone (with clearance) avoided
    assert check.reached[-1] == sent.counts["mission"] - 1


def test_demo_runs_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--out", str(tmp_path), "--time-scale", "100"]) == 0
    out = capsys.readouterr().out
    assert "each verified by download" in out
    assert "every leg inside the fence and clear of every no-fly zone" in out
    for name in ("route.plan", "route.rrd", "route.png"):
        assert (tmp_path / name).stat().st_size > 0
