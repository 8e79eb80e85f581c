"""Surveys around no-fly zones, flown in the simulated vehicle under both personalities.

A seeded concave area of 0.1 km² with three trees or masts (circles) and a no-fly strip across it
is planned with :func:`uav_planner.survey`, uploaded (take-off, the survey's items, a landing) and
flown; the vehicle's camera triggers as each autopilot's does. What was flown is checked apart
from the planner: no leg of the streamed track leaves the fence or enters a zone's clearance, and
the footprints of the photos the vehicle took cover the free survey area.
"""

from __future__ import annotations

import pytest

from uav_planner.bench.survey_flight import SurveyFlight, fly_survey
from uav_planner.bench.surveymaps import BENCH_CAMERA, survey_map
from uav_planner.mission import Flavour, GeoCircle
from uav_planner.planning.camera import CameraCalc
from uav_planner.planning.survey import SurveyOptions
from uav_planner.vocabulary import Command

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
