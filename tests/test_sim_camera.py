"""The simulated camera triggers as ArduPilot's and PX4's firmware do; its photos' coverage."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from shapely.geometry import box

from uav_planner.geometry.frames import LocalFrame
from uav_planner.mavlink.wire import mavlink
from uav_planner.mission import Flavour, MissionItem
from uav_planner.planning.camera import CameraCalc
from uav_planner.sim.camera import Photo, SimCamera
from uav_planner.sim.flight import check_photos
from uav_planner.vocabulary import Command, Frame

AP, PX4 = Flavour.ARDUPILOT, Flavour.PX4


def _dist(d: float, once: float = 1.0) -> MissionItem:
    return MissionItem(Command.DO_SET_CAM_TRIGG_DIST, Frame.MISSION, param1=d, param3=once)


def _capture(interval_s: float = 0.0, count: float = 1.0) -> MissionItem:
    return MissionItem(Command.IMAGE_START_CAPTURE, Frame.MISSION, param2=interval_s, param3=count)


def _fly(cam: SimCamera, *points: tuple[float, float], speed: float = 5.0) -> None:
    """Fly straight through ``points`` (metres, at 30 m) at ``speed``, from the last photo's time."""
    t = cam.shots[-1].time_s if cam.shots else 0.0
    for a, b in itertools.pairwise(points):
        pa, pb = np.array([*a, 30.0]), np.array([*b, 30.0])
        dt = float(np.hypot(*(pb - pa)[:2])) / speed
        heading = math.degrees(math.atan2(pb[0] - pa[0], pb[1] - pa[1])) % 360
        cam.moved(pa, pb, t, t + dt, heading)
        t += dt


def _xs(cam: SimCamera) -> list[float]:
    return [round(float(s.at[0]), 6) for s in cam.shots]


HERE = np.array([0.0, 0.0, 30.0])


@pytest.mark.parametrize("flavour", [AP, PX4])
def test_distance_trigger_with_one_image_now(flavour: Flavour) -> None:
    """QGC's entry (d, 0, 1) and exit (0, 0, 1): a photo at each, one every d between."""
    cam = SimCamera(flavour)
    cam.command(_dist(10.0), HERE, 0.0, 90.0)
    _fly(cam, (0, 0), (35, 0))
    cam.command(_dist(0.0), np.array([35.0, 0.0, 30.0]), 7.0, 90.0)
    _fly(cam, (35, 0), (80, 0))  # off: nothing more
    assert _xs(cam) == [0, 10, 20, 30, 35]
    assert [round(s.time_s, 6) for s in cam.shots[:4]] == [0, 2, 4, 6]
    assert all(s.heading_deg == 90.0 for s in cam.shots)


def test_starting_without_one_image_now_differs() -> None:
    """ArduPilot counts from the start without a photo there; PX4 takes one (first position)."""
    shots = {}
    for flavour in (AP, PX4):
        cam = SimCamera(flavour)
        cam.command(_dist(10.0, once=0.0), HERE, 0.0, 90.0)
        _fly(cam, (0, 0), (25, 0))
        shots[flavour] = _xs(cam)
    assert shots[AP] == [10, 20]
    assert shots[PX4] == [0, 10, 20]


def test_pause_and_restart() -> None:
    """A distance of 0 stops it; a new start counts afresh from there."""
    for flavour in (AP, PX4):
        cam = SimCamera(flavour)
        cam.command(_dist(10.0), HERE, 0.0, 0.0)
        _fly(cam, (0, 0), (15, 0))
        cam.command(_dist(0.0, once=0.0), np.array([15.0, 0.0, 30.0]), 3.0, 0.0)
        _fly(cam, (15, 0), (40, 0))
        cam.command(_dist(10.0), np.array([40.0, 0.0, 30.0]), 8.0, 0.0)
        _fly(cam, (40, 0), (55, 0))
        assert _xs(cam) == [0, 10, 40, 50], flavour


def test_distance_is_straight_from_the_last_photo() -> None:
    """Out 8 m and back: 16 m flown, never 10 m from the photo, so no second photo."""
    cam = SimCamera(AP)
    cam.command(_dist(10.0), HERE, 0.0, 0.0)
    _fly(cam, (0, 0), (8, 0), (0, 0.5), (6.5, 6.5))
    assert len(cam.shots) == 1
    _fly(cam, (6.5, 6.5), (8, 8))  # now 11.3 m away: crossed 10 m at (7.07, 7.07)
    assert len(cam.shots) == 2
    assert np.allclose(cam.shots[1].at[:2], [10 / math.sqrt(2)] * 2)


@pytest.mark.parametrize("flavour", [AP, PX4])
def test_single_captures(flavour: Flavour) -> None:
    """QGC's hover-and-capture item and DO_DIGICAM_CONTROL (shoot: param5 1) take one photo."""
    cam = SimCamera(flavour)
    cam.command(_capture(), HERE, 0.0, 45.0)
    digicam = MissionItem(mavlink.MAV_CMD_DO_DIGICAM_CONTROL, Frame.MISSION, x=1)
    cam.command(digicam, HERE, 1.0, 45.0)
    cam.command(MissionItem(mavlink.MAV_CMD_DO_DIGICAM_CONTROL, Frame.MISSION), HERE, 2.0, 45.0)
    _fly(cam, (0, 0), (50, 0))
    assert len(cam.shots) == 2


def test_capture_by_time_is_ardupilots_own() -> None:
    """Every 2 s, 3 photos: ArduPilot's camera; PX4 sends it on to a camera component."""
    for flavour, want in ((AP, [0.0, 10.0, 20.0]), (PX4, [])):
        cam = SimCamera(flavour)
        cam.command(_capture(2.0, 3.0), HERE, 0.0, 90.0)
        _fly(cam, (0, 0), (60, 0))
        assert _xs(cam) == want, flavour


def test_one_photo_per_firmware_loop_at_most() -> None:
    """A 1 cm trigger distance at 15 m/s: one photo each 1/50 s (ArduPilot's camera loop)."""
    cam = SimCamera(AP)
    cam.command(_dist(0.01), HERE, 0.0, 90.0)
    _fly(cam, (0, 0), (15, 0), speed=15.0)
    assert 50 <= len(cam.shots) <= 52


def _row(n: int, step: float, alt: float = 40.0) -> list[Photo]:
    frame = LocalFrame(47.0, 8.0)
    lat, lon = frame.to_geo(np.c_[np.arange(n) * step, np.zeros(n)]).T
    return [Photo(k, float(k), float(lat[k]), float(lon[k]), alt, 90.0) for k in range(n)]


def test_photo_coverage_of_the_free_area() -> None:
    """A 20 m footprint every 10 m covers a 100 × 20 m strip; gaps and lower photos show."""
    cam = CameraCalc.manual(20.0, 20.0, 40.0)
    frame = LocalFrame(47.0, 8.0)
    strip = box(0.0, -10.0, 100.0, 10.0)
    full = check_photos(_row(11, 10.0), cam, strip, frame)
    assert full.count == 11 and full.coverage == pytest.approx(1.0)
    sparse = check_photos(_row(3, 40.0), cam, strip, frame)  # at 0, 40 and 80 m
    assert sparse.coverage == pytest.approx(0.5, abs=1e-6)
    low = check_photos(_row(11, 10.0, alt=20.0), cam, strip, frame)  # a 10 m footprint
    assert low.coverage == pytest.approx(0.5, abs=0.01)
    assert check_photos([], cam, strip, frame).coverage == 0.0
