"""Surveys around no-fly zones, flown in the simulated vehicle under both personalities.

A seeded concave area of 0.1 km² with three trees or masts (circles) and a no-fly strip across it
is planned with :func:`uav_planner.survey`, uploaded (take-off, the survey's items, a landing) and
flown; the vehicle's camera triggers as each autopilot's does. What was flown is checked apart
from the planner: no leg of the streamed track leaves the fence or enters a zone's clearance, and
the footprints of the photos the vehicle took cover the free survey area.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from sitl_helpers import MakeMemorySim

from uav_planner.bench.survey_flight import SurveyFlight, fly_survey
from uav_planner.bench.surveymaps import BENCH_CAMERA, survey_map
from uav_planner.geometry.frames import LocalFrame
from uav_planner.mavlink.discovery import connect_link
from uav_planner.mission import Flavour, GeoCircle, MissionItem, deg_e7
from uav_planner.planning.camera import CameraCalc
from uav_planner.planning.survey import SurveyOptions
from uav_planner.vocabulary import Command, Frame

MAP = survey_map(2, size_km2=0.1, zones=4, strip=True, convex=False)
"""Concave, 0.1 km²: the strip and three circles."""

FLAVOURS = [Flavour.ARDUPILOT, Flavour.PX4]


def _flown(flavour: Flavour, options: SurveyOptions, listen: str | None = None) -> SurveyFlight:
    area, zones = MAP.geo()
    assert sum(isinstance(z, GeoCircle) for z in zones) == 3 and MAP.strip
    return fly_survey(area, BENCH_CAMERA, zones, flavour, options=options, listen=listen)


def _check(f: SurveyFlight) -> None:
    assert f.track.reached[-1] == f.mission_items - 1  # flown to the landing
    assert f.track.ok, f"legs {f.track.violations} of the flown track leave the free space"
    assert f.coverage.coverage >= 0.99
    assert f.survey.coverage >= 0.99  # as planned, by the same measure


@pytest.mark.parametrize("flavour", FLAVOURS, ids=lambda f: f.name)
def test_survey_flies_round_the_zones_and_its_photos_cover_the_free_area(
    flavour: Flavour,
) -> None:
    f = _flown(flavour, SurveyOptions())
    _check(f)
    # The trigger is switched on and off by the items: the photos are those of the transects.
    triggers = [i for i in f.survey.items if i.command == Command.DO_SET_CAM_TRIGG_DIST]
    assert len(triggers) >= 2 * f.survey.cell_count
    # Against QGC's count of the same pattern: fewer in the turns, where the firmware measures
    # the straight distance from the last photo and QGC the path's length.
    assert 0.9 * f.survey.photo_count <= f.coverage.count <= 1.02 * f.survey.photo_count


@pytest.mark.parametrize("flavour", FLAVOURS, ids=lambda f: f.name)
def test_hover_and_capture_takes_one_photo_at_each_point(flavour: Flavour) -> None:
    f = _flown(flavour, SurveyOptions(hover_and_capture=True))
    _check(f)
    assert f.coverage.count == f.survey.photo_count == len(f.survey.photos)


def test_without_a_trigger_distance_no_photo_is_taken() -> None:
    """A camera with no trigger distance: no camera items, so no photo and no coverage."""
    area, zones = MAP.geo()
    camera = CameraCalc.manual(BENCH_CAMERA.spacing_m, 0.0, BENCH_CAMERA.distance_to_surface_m)
    f = fly_survey(area, camera, zones, Flavour.PX4)
    assert f.track.ok and f.track.reached[-1] == f.mission_items - 1
    assert f.coverage.count == 0 and f.coverage.coverage == 0.0


def test_survey_over_udp() -> None:
    """The same survey over a UDP socket on 127.0.0.1, ArduPilot: as on the in-memory link."""
    f = _flown(Flavour.ARDUPILOT, SurveyOptions(), listen="udpin:127.0.0.1:0")
    _check(f)


@pytest.mark.parametrize("flavour", FLAVOURS, ids=lambda f: f.name)
def test_each_photo_is_reported_to_the_ground_station(
    flavour: Flavour, memory_sim: MakeMemorySim
) -> None:
    """CAMERA_FEEDBACK (ArduPilot: where, height, heading) or CAMERA_TRIGGER (PX4) per photo.

    Take-off, trigger every 10 m with one photo now, 45 m north, trigger off with one photo,
    land: photos at 0, 10, 20, 30 and 40 m, and at 43 m, where the vehicle turns for the
    landing within its 2 m acceptance radius.
    """
    home = (47.397742, 8.545594)
    frame = LocalFrame(*home)
    north = frame.to_geo(np.array([0.0, 45.0]))
    rel = Frame.GLOBAL_RELATIVE_ALT_INT

    def trigger(d: float) -> MissionItem:
        return MissionItem(Command.DO_SET_CAM_TRIGG_DIST, Frame.MISSION, param1=d, param3=1.0)

    items = [
        MissionItem(Command.NAV_TAKEOFF, rel, deg_e7(home[0]), deg_e7(home[1]), 30.0),
        trigger(10.0),
        MissionItem(Command.NAV_WAYPOINT, rel, deg_e7(north[0]), deg_e7(north[1]), 30.0),
        trigger(0.0),
        MissionItem(Command.NAV_LAND, rel, deg_e7(north[0]), deg_e7(north[1]), 0.0),
    ]
    if flavour is Flavour.ARDUPILOT:
        home_wp = MissionItem(
            Command.NAV_WAYPOINT, Frame.GLOBAL_INT, deg_e7(home[0]), deg_e7(home[1])
        )
        items.insert(0, home_wp)
    sim, link = memory_sim(flavour=flavour, home=(*home, 488.0), time_scale=100.0)
    told: list[Any] = []
    with connect_link(link, timeout_s=3) as vehicle:
        vehicle.upload(items)
        vehicle.arm()
        vehicle.start_mission()
        deadline = link.clock() + 30.0
        kinds = ["CAMERA_FEEDBACK", "CAMERA_TRIGGER", "MISSION_ITEM_REACHED"]
        while link.clock() < deadline:
            msg = link.recv(kinds, 0.05)
            if msg is None or msg.get_type() == "MISSION_ITEM_REACHED":
                if msg is not None and msg.seq == len(items) - 1:
                    break
                continue
            told.append(msg)
    photos = sim.photos()
    xy = frame.to_local(np.array([(p.lat, p.lon) for p in photos]))
    assert np.allclose(xy[:, 1], [0, 10, 20, 30, 40, 43], atol=0.05)
    assert all(p.alt_m == pytest.approx(30.0) for p in photos)
    assert all(min(p.heading_deg, 360 - p.heading_deg) < 0.01 for p in photos[1:])  # north
    assert len(told) == len(photos)
    if flavour is Flavour.ARDUPILOT:
        assert [m.get_type() for m in told] == ["CAMERA_FEEDBACK"] * 6
        assert [m.img_idx for m in told] == list(range(6))
        assert [m.lat for m in told] == [deg_e7(p.lat) for p in photos]
        assert [m.alt_rel for m in told] == pytest.approx([30.0] * 6)
    else:
        assert [m.get_type() for m in told] == ["CAMERA_TRIGGER"] * 6
        assert [m.seq for m in told] == list(range(6))
