"""A planned fixed-wing route, uploaded and flown by the fixed-wing simulator, both firmwares.

The route is a Dubins route written as corner waypoints whose param2 makes the firmware start
each turn where the planned arc starts; the simulator flies it at 20 m/s, banking at most 30°, in
still air and in a 10 m/s wind, and the streamed track must keep the clearance. It must also be
the track :func:`~uav_planner.planning.fixed_wing.predict_track` predicted.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString

from uav_planner.geometry.workspace import Workspace
from uav_planner.io import load_mission
from uav_planner.mavlink.client import FlightLog
from uav_planner.mavlink.discovery import connect
from uav_planner.mission import Flavour, MissionItem, deg_e7
from uav_planner.planning.fixed_wing import FixedWingOptions, check_flown, plan_leg_fixed_wing
from uav_planner.sim.camera import Photo
from uav_planner.sim.fixedwing import FixedWingSimVehicle, sim_vehicle
from uav_planner.sim.flight import check_flight
from uav_planner.sim.vehicle import SimConfig
from uav_planner.vehicle import Airframe, Firmware
from uav_planner.vocabulary import Command, Frame

ALT = 100.0


@pytest.fixture(scope="module")
def walls(tmp_path_factory: pytest.TempPathFactory) -> Workspace:
    doc = {
        "name": "walls",
        "frame": "local",
        "fence": [[0, 0], [2000, 0], [2000, 1200], [0, 1200]],
        "no_fly": [
            [[800, 0], [1000, 0], [1000, 800], [800, 800]],
            [[1300, 400], [1500, 400], [1500, 1200], [1300, 1200]],
        ],
        "start": [200, 200],
        "goal": [1800, 200],
        "altitude_m": ALT,
        "clearance_m": 10.0,
    }
    path = tmp_path_factory.mktemp("fw") / "walls.json"
    path.write_text(json.dumps(doc))
    return Workspace.from_mission(load_mission(path))


def _items(ws: Workspace, waypoints: np.ndarray, acceptance: np.ndarray, home: bool) -> list:
    ll = ws.frame.to_geo(waypoints)
    rel = Frame.GLOBAL_RELATIVE_ALT_INT
    out = []
    if home:  # ArduPilot: item 0 is home
        out.append(
            MissionItem(Command.NAV_WAYPOINT, Frame.GLOBAL, deg_e7(ll[0, 0]), deg_e7(ll[0, 1]))
        )
    out.append(MissionItem(Command.NAV_TAKEOFF, rel, deg_e7(ll[0, 0]), deg_e7(ll[0, 1]), ALT))
    for (lat, lon), acc in zip(ll[1:], acceptance[1:], strict=True):
        out.append(
            MissionItem(Command.NAV_WAYPOINT, rel, deg_e7(lat), deg_e7(lon), ALT, param2=acc)
        )
    return out


def _fly(
    airframe: Airframe,
    flavour: Flavour,
    home: tuple[float, float],
    items: list[MissionItem],
    wind: tuple[float, float] = (0.0, 0.0),
) -> tuple[FlightLog, tuple[Photo, ...]]:
    """Upload ``items`` to a fixed-wing simulator at ``home`` (lat, lon), fly them to the last.

    Returns the streamed flight and the photos the simulated camera took.
    """
    cfg = SimConfig(
        flavour=flavour, home=(home[0], home[1], 0.0), time_scale=50.0, position_rate_hz=50.0
    )
    sim = sim_vehicle("udpin:127.0.0.1:0", cfg, airframe, wind=wind)
    assert isinstance(sim, FixedWingSimVehicle)
    sim.start()
    try:
        with connect(sim.client_url, timeout_s=3, target_system=1) as vehicle:
            vehicle.upload(items, verify=False)
            vehicle.arm()
            vehicle.start_mission()
            flight = vehicle.follow(len(items) - 1, timeout_s=60.0)
        return flight, sim.photos()
    finally:
        sim.stop(timeout_s=2.0)


@pytest.mark.parametrize("wind", [(0.0, 0.0), (0.0, 10.0)], ids=["still", "wind10"])
@pytest.mark.parametrize("firmware", [Firmware.ARDUPLANE, Firmware.PX4], ids=lambda f: f.value)
def test_fixed_wing_flies_the_planned_route(
    walls: Workspace, firmware: Firmware, wind: tuple[float, float]
) -> None:
    airframe = Airframe(
        firmware=firmware, cruise_m_s=20.0, max_bank_deg=30.0, wind_m_s=abs(wind[1])
    )
    # Planned from the top of the take-off's straight climb-out east, as route_mission does.
    top = (30.0 + airframe.climb_out_m(ALT), 200.0)
    leg = plan_leg_fixed_wing(walls, top, 0.0, (1800, 200), airframe, FixedWingOptions(wind=wind))
    assert leg.ok
    launch = np.array([[30.0, 200.0]])
    waypoints = np.vstack([launch, leg.waypoints])
    acceptance = np.concatenate([[0.0], leg.acceptance])
    flavour = Flavour.PX4 if firmware is Firmware.PX4 else Flavour.ARDUPILOT
    ll0 = walls.frame.to_geo(launch)[0]
    items = _items(walls, waypoints, acceptance, flavour is Flavour.ARDUPILOT)
    flight, _ = _fly(airframe, flavour, (ll0[0], ll0[1]), items, wind)
    check = check_flight(flight, walls)
    assert check.ok, f"legs {check.violations} of the flown track leave the free space"
    assert check.reached[-1] == len(items) - 1
    # The flown track is the one check_flown predicts for these items, and the planned route
    # after the climb-out (streamed samples lie on them within a few metres).
    mission = items[1:] if flavour is Flavour.ARDUPILOT else items
    predicted, breaches = check_flown(mission, airframe, walls, home=launch[0], wind=wind)
    assert not breaches
    gap = shapely.distance(shapely.points(check.track), LineString(predicted.xy))
    assert float(np.max(gap)) < 5.0
    if wind == (0.0, 0.0):  # in wind the climb-out drifts off its line (check_flown's too)
        planned = LineString(np.vstack([launch, leg.track.xy]))
        assert float(np.max(shapely.distance(shapely.points(check.track), planned))) < 5.0


def test_copters_keep_the_copter_simulator() -> None:
    sim = sim_vehicle("udpin:127.0.0.1:0", SimConfig(), Airframe.for_mav_type(2))
    try:
        assert not isinstance(sim, FixedWingSimVehicle)
    finally:
        sim.stop(timeout_s=1.0)


@pytest.mark.parametrize("firmware", [Firmware.ARDUPLANE, Firmware.PX4], ids=lambda f: f.value)
def test_loiter_turns_are_flown_as_check_flown_predicts(
    walls: Workspace, firmware: Firmware
) -> None:
    airframe = Airframe(firmware=firmware)
    flavour = Flavour.PX4 if firmware is Firmware.PX4 else Flavour.ARDUPILOT
    home_xy = np.array([200.0, 200.0])
    ll = walls.frame.to_geo(np.array([home_xy, [500.0, 1000.0], [1150.0, 1000.0], [1150.0, 200.0]]))
    rel = Frame.GLOBAL_RELATIVE_ALT_INT
    items = [MissionItem(Command.NAV_WAYPOINT, Frame.GLOBAL, deg_e7(ll[0, 0]), deg_e7(ll[0, 1]))]
    items = items if flavour is Flavour.ARDUPILOT else []
    items += [
        MissionItem(Command.NAV_TAKEOFF, rel, deg_e7(ll[0, 0]), deg_e7(ll[0, 1]), ALT),
        MissionItem(Command.NAV_WAYPOINT, rel, deg_e7(ll[1, 0]), deg_e7(ll[1, 1]), ALT),
        MissionItem(18, rel, deg_e7(ll[2, 0]), deg_e7(ll[2, 1]), ALT, param1=2.0, param3=120.0),
        MissionItem(Command.NAV_WAYPOINT, rel, deg_e7(ll[3, 0]), deg_e7(ll[3, 1]), ALT),
    ]
    flown_items = [it for it in items if it.frame != Frame.GLOBAL]
    predicted, breaches = check_flown(flown_items, airframe, walls, home=home_xy)
    assert breaches == []  # a 120 m circle around (1150, 1000) between the walls is clear
    flight, _ = _fly(airframe, flavour, (ll[0, 0], ll[0, 1]), items)
    check = check_flight(flight, walls)
    assert check.ok
    gap = shapely.distance(shapely.points(check.track), LineString(predicted.xy))
    assert float(np.max(gap)) < 5.0
    # Two turns on the circle: many streamed points 120 m (scaled: ArduPlane) from the centre.
    r = airframe.loiter_radius(120.0)
    on = np.abs(np.hypot(*(check.track - (1150.0, 1000.0)).T) - r) < 3.0
    assert on.sum() > 50


@pytest.mark.parametrize("firmware", [Firmware.ARDUPLANE, Firmware.PX4], ids=lambda f: f.value)
def test_a_plane_photographs_by_distance_along_its_track(
    walls: Workspace, firmware: Firmware
) -> None:
    """DO_SET_CAM_TRIGG_DIST on a plane: a photo every 100 m of the flown track, as a copter's."""
    airframe = Airframe(firmware=firmware)
    flavour = Flavour.PX4 if firmware is Firmware.PX4 else Flavour.ARDUPILOT
    xy = np.array([[200.0, 200.0], [200.0, 1000.0], [700.0, 1000.0]])
    items = _items(walls, xy, np.zeros(len(xy)), flavour is Flavour.ARDUPILOT)
    at = 1 if flavour is Flavour.ARDUPILOT else 0  # the take-off
    trigger = MissionItem(Command.DO_SET_CAM_TRIGG_DIST, Frame.MISSION, 0, 0, 0.0, param1=100.0)
    items.insert(at + 1, trigger)
    ll0 = walls.frame.to_geo(xy[:1])[0]
    _, photos = _fly(airframe, flavour, (ll0[0], ll0[1]), items)
    # 1 300 m of legs (ArduPlane's 387 m climb-out comes before the trigger item).
    assert len(photos) >= (8 if flavour is Flavour.ARDUPILOT else 11)
    local = walls.frame.to_local(np.array([(p.lat, p.lon) for p in photos]))
    gaps = np.hypot(*np.diff(local, axis=0).T)
    assert np.all(gaps <= 100.0 + 20.0 * 0.05 + 1.0)  # one 20 m/s step past the distance at most
    assert np.median(gaps) == pytest.approx(100.0, abs=2.0)
