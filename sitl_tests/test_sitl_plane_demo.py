"""A plane's mission end to end: ``demo --vehicle plane`` and ``sim --vehicle plane --wind``.

The bundled plane mission (missions/plane/farmland_plane.plan) is routed for a fixed wing,
uploaded, verified, and flown by the fixed-wing simulator with each firmware's guidance, in
still air and in a 10 m/s wind, with no breach of the fence or the zones' clearance.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString
from sitl_helpers import ROOT

from uav_planner.cli import main
from uav_planner.demo import PLANE_MISSION, run_plane_demo
from uav_planner.io import read_mission
from uav_planner.mavlink.discovery import connect
from uav_planner.mavlink.upload import upload_mission
from uav_planner.planning.missions import route_mission
from uav_planner.planning.planners import Planner
from uav_planner.sim.flight import check_flight
from uav_planner.vehicle import Airframe, Firmware


@pytest.mark.parametrize(
    ("flavour", "wind", "guidance"),
    [("ardupilot", "0,0", "ArduPlane L1"), ("px4", "10,90", "PX4 NPFG")],
    ids=["arduplane-still", "px4-wind10"],
)
def test_plane_demo_flies_its_mission_with_no_breach(
    flavour: str, wind: str, guidance: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["demo", "--vehicle", "plane", "--flavour", flavour, "--wind", wind]
    argv += ["--planner", "informed-rrt-star", "--out", str(tmp_path), "--time-scale", "100"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "for a fixed wing (20 m/s, 30° bank" in out and guidance in out
    assert f"uploaded to a simulated {flavour} vehicle" in out
    assert "each verified by download" in out
    assert "every leg inside the fence and clear of every no-fly zone" in out
    for name in ("route.plan", "route.rrd", "route.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert read_mission(tmp_path / "route.plan").info.vehicle_type == 1


def test_sim_command_flies_a_plane_in_the_wind() -> None:
    """``sim --vehicle plane --wind 10,180 --home``: flown as predicted in that wind, clear.

    The wind blows from the south (towards the north) at 10 m/s.
    """
    mission = read_mission(PLANE_MISSION)
    airframe = Airframe()
    route = route_mission(
        mission, Planner("informed-rrt-star"), airframe=airframe.with_options(wind_m_s=10.0)
    )
    ws = route.workspace
    assert ws is not None
    command = [sys.executable, "-m", "uav_planner", "sim", "--listen", "udpin:127.0.0.1:0"]
    command += ["--vehicle", "plane", "--wind", "10,180", "--time-scale", "20"]
    command += ["--home", f"{mission.home[0]},{mission.home[1]}", "--duration", "60"]
    with subprocess.Popen(command, stdout=subprocess.PIPE, text=True, cwd=ROOT) as proc:
        try:
            assert proc.stdout is not None
            line = proc.stdout.readline()
            assert line.startswith("simulated ardupilot fixed-wing (ArduPlane L1) vehicle on")
            url = line.rsplit(" ", 1)[1].strip()
            with connect(url, timeout_s=5, target_system=1) as vehicle:
                sent = upload_mission(vehicle, route.mission, timeout_s=30.0)
                vehicle.arm()
                vehicle.start_mission()
                flight = vehicle.follow(sent.counts["mission"] - 1, timeout_s=50.0)
        finally:
            proc.terminate()
            proc.wait(timeout=5)
    check = check_flight(flight, ws)
    assert check.ok, f"legs {check.violations} of the flown track leave the free space"
    windy = route.predicted_track(airframe, (0.0, 10.0)).xy
    still = route.predicted_track(airframe).xy
    on_windy = shapely.distance(shapely.points(check.track), LineString(windy))
    on_still = shapely.distance(shapely.points(check.track), LineString(still))
    assert float(np.max(on_windy)) < 5.0
    assert float(np.max(on_still)) > 20.0  # the wind moved it: not the still-air track


def test_a_plane_mission_with_nothing_to_avoid_is_flown_as_it_is(tmp_path: Path) -> None:
    mission = read_mission(PLANE_MISSION)
    clear = replace(mission, fence=(), no_fly=(), no_fly_circles=())
    said: list[str] = []
    run_plane_demo(
        clear, Airframe(firmware=Firmware.PX4), tmp_path, time_scale=100.0, say=said.append
    )
    assert "0 of 5 legs rerouted" in said[0] and "PX4 NPFG" in said[0]
    assert said[-1].endswith("nothing to avoid, nothing to check")
    assert (tmp_path / "route.png").stat().st_size > 0
