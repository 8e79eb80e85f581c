"""A planned survey flown in the simulated vehicle, and checked: breaches and photo coverage.

:func:`fly_survey` plans a survey with :func:`~uav_planner.planning.survey.survey`, uploads it
(take-off at its first point, its items, a landing at its last) with
:func:`~uav_planner.mavlink.upload.upload_mission` to a simulated ArduPilot or PX4 vehicle,
flies it, and checks what was flown apart from the planner: the streamed track against a
workspace built from the uploaded mission (:func:`~uav_planner.sim.flight.check_flight`:
fence, zones, clearance)
and the photos the vehicle's camera took against the free survey area
(:func:`~uav_planner.sim.flight.check_photos`). For the SITL tests and
``benchmarks/survey_bench.py --fly``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from shapely.geometry import Polygon

from ..geometry.frames import LocalFrame
from ..geometry.workspace import Workspace
from ..mavlink.discovery import connect, connect_link
from ..mavlink.upload import upload_mission
from ..mission import Entry, Flavour, GeoCircle, LatLon, Mission, MissionItem, Ring, deg_e7
from ..planning.camera import CameraCalc
from ..planning.survey import SurveyOptions, SurveyResult, survey
from ..sim.camera import Photo
from ..sim.flight import FlightCheck, PhotoCheck, check_flight, check_photos
from ..sim.vehicle import SimConfig, SimVehicle
from ..vocabulary import Command, Frame

FENCE_MARGIN_M = 10.0
"""How far the fence lies outside the area, beyond the turnaround distance and the clearance,
metres."""

HOME_AMSL_M = 488.0
"""Home's height above mean sea level, metres (PX4 SITL's)."""


@dataclass(frozen=True)
class SurveyFlight:
    """A survey as planned and as flown.

    Attributes
    ----------
    survey
        The plan.
    photos
        The photos the vehicle took.
    track
        The flown track's check against the checker's own workspace (``violations``: its legs
        that leave the fence or come within the clearance of a zone).
    coverage
        The photos' footprints against the free survey area.
    mission_items
        Items uploaded (take-off, the survey's, the landing), in the vehicle's numbering.
    """

    survey: SurveyResult
    photos: tuple[Photo, ...]
    track: FlightCheck
    coverage: PhotoCheck
    mission_items: int


def fly_survey(
    area: Sequence[LatLon],
    camera: CameraCalc,
    zones: Sequence[Ring | GeoCircle],
    flavour: Flavour,
    *,
    options: SurveyOptions | None = None,
    clearance_m: float = 5.0,
    speed_m_s: float = 15.0,
    listen: str | None = None,
    timeout_s: float = 60.0,
) -> SurveyFlight:
    """Plan a survey of ``area`` around ``zones``, fly it in a simulated vehicle and check it.

    Parameters
    ----------
    area, camera, zones, options, clearance_m
        As :func:`~uav_planner.planning.survey.survey`; the fence is the area grown by the
        turnaround distance, the clearance and :data:`FENCE_MARGIN_M`.
    flavour
        The simulated autopilot.
    speed_m_s
        The vehicle's speed, m/s (it flies at 1000× real time).
    listen
        The vehicle's connection string (``udpin:127.0.0.1:0``); None: an in-memory link in
        fake time (no socket, no sleep).
    timeout_s
        Bound on the upload and on the flight, seconds of the link's clock.

    Raises
    ------
    MissionError
        The survey cannot be planned.
    MavlinkError
        The upload fails or the flight does not end within ``timeout_s``.
    """
    opts = options or SurveyOptions()
    frame = LocalFrame(float(area[0][0]), float(area[0][1]))
    poly = Polygon(frame.to_local(np.asarray(area, dtype=np.float64)))
    grown = poly.buffer(opts.turnaround_m + clearance_m + FENCE_MARGIN_M, join_style="mitre")
    fence: Ring = tuple(
        (float(a), float(b)) for a, b in frame.to_geo(np.asarray(grown.exterior.coords)[:-1])
    )
    result = survey(area, camera, zones, options=opts, clearance_m=clearance_m, fence=[fence])
    mission = survey_mission(result, frame, zones, fence, clearance_m)
    config = SimConfig(
        flavour=flavour,
        home=(*mission.home, HOME_AMSL_M),
        speed_m_s=speed_m_s,
        climb_m_s=5.0,
        time_scale=1000.0,
        position_rate_hz=50.0,
    )
    if listen is None:
        sim, link = SimVehicle.in_memory(config)
        vehicle = connect_link(link, "memory", timeout_s=5.0, target_system=1)
    else:
        sim = SimVehicle(listen, config).start()
        vehicle = connect(sim.client_url, timeout_s=5.0, target_system=1)
    try:
        report = upload_mission(vehicle, mission, timeout_s=timeout_s)
        vehicle.arm()
        vehicle.start_mission()
        last = report.counts["mission"] - 1
        flight = vehicle.follow(last, timeout_s=timeout_s)
    finally:
        vehicle.close()
        sim.stop()
    photos = sim.photos()
    return SurveyFlight(
        result,
        photos,
        check_flight(flight, Workspace.from_mission(mission)),
        check_photos(photos, camera, result.free, frame),
        last + 1,
    )


def survey_mission(
    result: SurveyResult,
    frame: LocalFrame,
    zones: Sequence[Ring | GeoCircle],
    fence: Ring,
    clearance_m: float,
) -> Mission:
    """A mission that flies ``result``: take off at its first point, land at its last.

    Home is the first point, so that no leg joins the survey from elsewhere; ``frame`` is the
    one of the survey's ``path``. The zones, fence and clearance are the mission's, so that the
    upload checks every leg and sends them as the geofence.
    """
    (lat0, lon0), (lat1, lon1) = frame.to_geo(result.path[[0, -1]])
    first = next(i for i in result.items if i.command == Command.NAV_WAYPOINT)
    takeoff = MissionItem(
        int(Command.NAV_TAKEOFF), first.frame, deg_e7(lat0), deg_e7(lon0), first.z, param4=math.nan
    )
    land = MissionItem(
        int(Command.NAV_LAND),
        int(Frame.GLOBAL_RELATIVE_ALT_INT),
        deg_e7(lat1),
        deg_e7(lon1),
        0.0,
        param4=math.nan,
    )
    entries = (Entry(takeoff), *(Entry(i) for i in result.items), Entry(land))
    return Mission(
        "survey",
        (float(lat0), float(lon0)),
        (float(lat1), float(lon1)),
        altitude_m=first.z,
        clearance_m=clearance_m,
        fence=(fence,),
        no_fly=tuple(z for z in zones if not isinstance(z, GeoCircle)),
        no_fly_circles=tuple(z for z in zones if isinstance(z, GeoCircle)),
        home_amsl_m=HOME_AMSL_M,
        entries=entries,
    )
