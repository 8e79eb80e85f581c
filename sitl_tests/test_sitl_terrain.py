"""Missions over terrain, flown in the simulator by both personalities: 0 strikes, 0 breaches.

A mission at 60 m above home crosses a hill 150 m high: flown as written it hits the hill (the
ground check must say so), and with its heights from :func:`~uav_planner.terrain.apply_terrain`
(AMSL items for PX4, relative ones for ArduPilot) the streamed track keeps 30–120 m above the
DEM all the way (:func:`~uav_planner.sim.flight.check_ground`), take-off climb aside.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from sitl_helpers import MakeSim, fly_mission

from uav_planner.mavlink.discovery import connect
from uav_planner.mavlink.upload import upload_mission
from uav_planner.mission import Entry, Flavour, Mission, MissionInfo, MissionItem, deg_e7
from uav_planner.sim.flight import GroundCheck, check_ground
from uav_planner.terrain import Terrain, TerrainOptions, apply_terrain
from uav_planner.terrain.dem import Grid
from uav_planner.vocabulary import Command, Frame

STEP = 1 / 1200
TOP, LEFT, SIZE = 47.2, 8.0, 241


def _hill() -> Terrain:
    """300 m ground with a round hill 150 m high (σ 15 posts, about 1 km) at post (120, 120)."""
    rows, cols = np.indices((SIZE, SIZE), dtype=np.float64)
    h = 300.0 + 150.0 * np.exp(-((rows - 120) ** 2 + (cols - 120) ** 2) / (2 * 15.0**2))
    return Terrain([Grid(h, (STEP, 0.0, LEFT, 0.0, -STEP, TOP), None, "hill", 1.0)])


def _at(col: float, row: float) -> tuple[int, int]:
    return deg_e7(TOP - row * STEP), deg_e7(LEFT + col * STEP)


def _mission(flavour: Flavour) -> Mission:
    rel = Frame.GLOBAL_RELATIVE_ALT_INT
    takeoff = Entry(MissionItem(Command.NAV_TAKEOFF, rel, 0, 0, 60.0), label="takeoff")
    points = [(70, 118), (170, 122), (165, 90), (75, 150)]  # over the hill and back across it
    wps = [
        Entry(MissionItem(Command.NAV_WAYPOINT, rel, *_at(c, r), 60.0), label=f"wp{k}")
        for k, (c, r) in enumerate(points)
    ]
    home = (TOP - 120 * STEP, LEFT + 50 * STEP)
    info = MissionInfo(firmware_type=flavour.autopilot, vehicle_type=2, cruise_speed_m_s=15.0)
    return Mission("hill", home, home, entries=(takeoff, *wps), info=info)


def _fly(make_sim: MakeSim, mission: Mission, flavour: Flavour, home_m: float) -> GroundCheck:
    flight = fly_mission(make_sim, mission, flavour, home_m, timeout_s=60.0)
    return check_ground(flight, _hill(), home_m, 30.0, 120.0)


@pytest.mark.parametrize("flavour", [Flavour.ARDUPILOT, Flavour.PX4], ids=lambda f: f.value)
def test_a_mission_over_a_hill_flies_in_the_band(make_sim: MakeSim, flavour: Flavour) -> None:
    terrain = _hill()
    user = _mission(flavour)
    home_m = terrain.height_at(*user.home)
    as_written = _fly(make_sim, replace(user, home_amsl_m=home_m), flavour, home_m)
    assert as_written.strikes  # 60 m above home flies into a 150 m hill
    out, report = apply_terrain(user, terrain, TerrainOptions(min_agl_m=30.0, max_agl_m=120.0))
    assert report.added >= 1 and report.worst_margin_m >= 0
    frames = {e.item.frame for e in out.entries if e.item.has_position}
    assert frames == (
        {Frame.GLOBAL_INT} if flavour is Flavour.PX4 else {Frame.GLOBAL_RELATIVE_ALT_INT}
    )
    flown = _fly(
        make_sim, replace(out, home_amsl_m=report.home_ground_m), flavour, report.home_ground_m
    )
    assert flown.strikes == () and flown.breaches == (), flown
    assert flown.lowest_agl_m >= 30.0 and flown.highest_agl_m <= 120.0


def test_terrain_frame_items_upload_and_read_back_on_ardupilot(make_sim: MakeSim) -> None:
    """ArduPilot keeps MAV_FRAME_GLOBAL_TERRAIN_ALT items; the upload's read-back accepts them."""
    terrain = _hill()
    user = _mission(Flavour.ARDUPILOT)
    out, _ = apply_terrain(user, terrain, TerrainOptions(terrain_frame=True))
    assert {e.item.frame for e in out.entries if e.item.has_position} == {
        Frame.GLOBAL_TERRAIN_ALT_INT
    }
    home_m = terrain.height_at(*user.home)
    sim = make_sim(flavour=Flavour.ARDUPILOT, home=(*user.home, home_m), time_scale=1000.0)
    with connect(sim.client_url, timeout_s=5, target_system=1) as vehicle:
        sent = upload_mission(vehicle, out, timeout_s=30.0)  # verify=True: read back, compared
    assert sent.counts["mission"] == len(out.entries) + 1
