"""``survey``: plan a camera survey of an area around its no-fly zones and write the mission.

The area is a GeoJSON polygon or a ``.plan``'s survey (else its geofence polygon):
:mod:`uav_planner.io.survey_area`. The zones come from the same sources as ``plan``'s: the area
file's own, ``--no-fly`` files and ``--zones`` (U-space). The camera and options are QGC's
``CameraCalc`` and survey options (:func:`~uav_planner.planning.survey.plan_survey`). The mission
written is a take-off at home, the survey's items and a return to launch; the legs from home and
back are routed around the zones with the exact shortest-path planner, and every leg is checked
again before anything is written.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from ..io.checks import file_name
from ..mission import Flavour
from ..options import ALTITUDE, NON_NEGATIVE, POSITIVE, latlon, number
from .common import (
    Commands,
    add_no_fly_option,
    add_report,
    add_zone_options,
    command,
    file_type,
    flight_of,
    read_zones,
)

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry

    from ..airspace import AirspaceReport
    from ..geometry.workspace import Workspace
    from ..io.survey_area import SurveyArea
    from ..mission import Entry, Mission
    from ..planning.camera import CameraCalc
    from ..planning.survey import SurveyOptions, SurveyResult

OUT_SUFFIXES = (".plan", ".waypoints")
"""What ``survey -o`` writes: a whole mission, as QGroundControl or Mission Planner reads it."""

DEFAULT_DISTANCE_M = 50.0
"""``--altitude`` when neither it nor ``--gsd`` is given, metres above home."""

DEFAULT_OVERLAP_PCT = 70.0
"""QGroundControl's default frontal and side overlap, percent."""

_SENSOR = ("sensor_width", "sensor_height", "image_width", "image_height", "focal_length")
_SURVEY_LABEL = "survey item "
_PERCENT = number(float, 0.0, high=100.0, open_high=True)


def _cmd_survey(args: argparse.Namespace) -> int:
    from ..errors import MissionError, MissionFileError
    from ..geometry.workspace import Workspace
    from ..io.outputs import check_outputs
    from ..io.survey_area import read_survey_area

    check_outputs({"the area": args.area}, {"--out": args.out, "--png": args.png})
    camera = _camera(args)
    options = _options(args)
    area = read_survey_area(args.area, clearance_m=args.clearance, home=args.home)
    mission = _with_zones(args, area)
    # Planned in (and zones weighed over) the fence, else a bound made for the survey; the
    # mission written keeps the files' fence only.
    fence = mission.fence
    mission = _bounded(mission, area, options.turnaround_m)
    mission, report = _airspace(args, mission, area, camera)
    try:
        ws = Workspace.from_mission(mission)
    except MissionError as e:
        raise MissionFileError.wrap(args.area, e) from None
    result = _plan(args, ws, area, camera, options)
    try:
        routed = replace(_route(mission, ws, result, camera), fence=fence)
    except MissionError as e:  # home in a zone or outside the fence
        raise MissionFileError.wrap(args.area, e) from None
    routed = _as_survey(routed, area, camera, options, result, _sensor(args))
    written = []
    if args.out:
        from ..io.export import write_routed

        out, _ = write_routed(args.out, routed, flavour=_flavour(args, mission))
        written.append(str(out))
    if args.png:
        from ..viz.survey_plot import plot_survey

        plot_survey(result, args.png)
        written.append(args.png)
    summary = _summary(result, routed, area, written)
    add_report(summary, report)
    if args.json:
        print(json.dumps(summary))
        return 0
    if report is not None:
        print("\n".join(report.lines()))
    print(
        f"{file_name(args.area)}: {mission.name}: {_summary_text(result)}, "
        f"{len(routed.entries)} items" + "".join(f"; wrote {file_name(p)}" for p in written)
    )
    return 0


def _summary_text(r: SurveyResult) -> str:
    return (
        f"coverage {100 * r.coverage:.1f} % of {r.free_area_m2 / 1e4:.2f} ha free, "
        f"{r.photo_count} photos, {r.length_m / 1000:.2f} km, ~{r.flight_time_s / 60:.1f} min, "
        f"{r.transect_count} transects in {r.cell_count} cells at {r.angle_deg % 180:.1f}°"
    )


def _camera(args: argparse.Namespace) -> CameraCalc:
    """The camera of the options: a sensor and lens, or a manual spacing and trigger distance."""
    from ..errors import OptionsError
    from ..planning.camera import CameraCalc

    sensor = {k: getattr(args, k) for k in _SENSOR}
    given = [k for k, v in sensor.items() if v is not None]
    if args.gsd is not None and args.altitude is not None:
        raise OptionsError("--gsd and --altitude both set the height: give one")
    if args.spacing is not None:
        if given or args.gsd is not None:
            flags = ", ".join(_flag(k) for k in given) or "--gsd"
            raise OptionsError(
                f"--spacing is a manual camera: leave out {flags}, or give the camera without "
                "--spacing"
            )
        return CameraCalc.manual(
            args.spacing,
            args.trigger_distance if args.trigger_distance is not None else 0.0,
            args.altitude if args.altitude is not None else DEFAULT_DISTANCE_M,
        )
    if args.trigger_distance is not None:
        raise OptionsError(
            "--trigger-distance goes with --spacing (a manual camera); a sensor's trigger "
            "distance follows from --frontal-overlap"
        )
    if len(given) != len(_SENSOR):
        missing = ", ".join(_flag(k) for k in _SENSOR if k not in given)
        raise OptionsError(
            f"no camera: give {missing}" + (" too" if given else "") + ", or a manual --spacing M"
        )
    return CameraCalc.from_sensor(
        sensor_width_mm=args.sensor_width,
        sensor_height_mm=args.sensor_height,
        image_width_px=args.image_width,
        image_height_px=args.image_height,
        focal_length_mm=args.focal_length,
        side_overlap_pct=args.side_overlap,
        frontal_overlap_pct=args.frontal_overlap,
        distance_to_surface_m=None if args.gsd is not None else _distance(args),
        gsd_cm_px=args.gsd,
        landscape=not args.portrait,
    )


def _sensor(args: argparse.Namespace) -> dict[str, Any] | None:
    """QGC's ``CameraCalc`` values of a camera given by its sensor; ``None`` for a manual one."""
    if args.spacing is not None:
        return None
    return {
        "SensorWidth": args.sensor_width,
        "SensorHeight": args.sensor_height,
        "ImageWidth": args.image_width,
        "ImageHeight": args.image_height,
        "FocalLength": args.focal_length,
        "SideOverlap": args.side_overlap,
        "FrontalOverlap": args.frontal_overlap,
        "Landscape": not args.portrait,
        "ValueSetIsDistance": args.gsd is None,
    }


def _distance(args: argparse.Namespace) -> float:
    return float(args.altitude) if args.altitude is not None else DEFAULT_DISTANCE_M


def _flag(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def _options(args: argparse.Namespace) -> SurveyOptions:
    from ..planning.survey import SurveyOptions

    return SurveyOptions(
        angle_deg=args.angle,
        turnaround_m=args.turnaround,
        fly_alternate=args.alternate_transects,
        trigger_in_turnaround=args.trigger_in_turnaround,
        hover_and_capture=args.hover_and_capture,
        refly_90=args.refly_90,
    )


def _with_zones(args: argparse.Namespace, area: SurveyArea) -> Mission:
    """The area's mission with the ``--no-fly`` files' zones added, as ``plan`` adds them."""
    from ..io import add_no_fly

    mission = area.mission
    for path in args.no_fly or ():
        mission = add_no_fly(mission, path)
    return mission


def _airspace(
    args: argparse.Namespace, mission: Mission, area: SurveyArea, camera: CameraCalc
) -> tuple[Mission, AirspaceReport | None]:
    """``mission`` with the ``--zones`` that apply as no-fly zones, at the survey's height.

    Without ``--duration-min`` the flight lasts the area over the spacing (the survey's lower
    bound) at the cruise speed, with the climb and descent.
    """
    zones = read_zones(args)
    if not zones:
        return mission, None
    from ..airspace import assess
    from ..airspace.rules import estimate_duration_s
    from ..geometry.frames import LocalFrame

    flying = replace(mission, altitude_m=camera.distance_to_surface_m)
    sweep_m = _area_geometry(area, LocalFrame(*mission.frame_origin)).area / camera.spacing_m
    estimate = estimate_duration_s(sweep_m, camera.distance_to_surface_m)
    report = assess(zones, flying, flight_of(args, flying, estimate_s=estimate))
    return replace(report.mission(), altitude_m=mission.altitude_m), report


def _area_geometry(area: SurveyArea, ws_frame: Any) -> BaseGeometry:
    """The area's polygons in local metres of ``ws_frame``."""
    import numpy as np
    import shapely
    from shapely.geometry import Polygon

    def local(ring: tuple[tuple[float, float], ...]) -> Any:
        return ws_frame.to_local(np.asarray(ring, dtype=np.float64))

    parts = [Polygon(local(outer), [local(h) for h in holes]) for outer, holes in area.polygons]
    return shapely.union_all(parts) if len(parts) > 1 else parts[0]


def _bounded(mission: Mission, area: SurveyArea, turnaround_m: float) -> Mission:
    """``mission``, with a fence made for the survey when the files give none.

    The area grown by the turnaround distance and the clearance bounds the flight (turnarounds
    may leave the area as QGC's do), as :func:`~uav_planner.survey` does, with home: the convex
    hull of both where home lies outside it (or the area has several parts).
    """
    import numpy as np
    import shapely
    from shapely.geometry import Point

    from ..geometry.frames import LocalFrame

    if mission.fence or mission.fence_circles:
        return mission
    frame = LocalFrame(*mission.frame_origin)
    margin = turnaround_m + mission.clearance_m + 1.0
    grown = _area_geometry(area, frame).buffer(margin, join_style="mitre")
    home = Point(frame.point_to_local(mission.home))
    hull = grown
    if grown.geom_type != "Polygon" or not grown.contains(home):
        hull = shapely.union_all([grown, home.buffer(margin)]).convex_hull
    ring = frame.to_geo(np.asarray(hull.exterior.coords[:-1], dtype=np.float64))
    return replace(mission, fence=(tuple((float(a), float(b)) for a, b in ring),))


def _plan(
    args: argparse.Namespace,
    ws: Workspace,
    area: SurveyArea,
    camera: CameraCalc,
    options: SurveyOptions,
) -> SurveyResult:
    import numpy as np

    from ..errors import MissionError, MissionFileError
    from ..planning.survey import plan_survey

    home = np.asarray(ws.frame.point_to_local(area.mission.home))
    geometry = _area_geometry(area, ws.frame)
    try:
        return plan_survey(
            ws,
            geometry,  # a MultiPolygon is swept as its parts
            camera,
            options,
            start=home,
            speed_m_s=args.speed,
        )
    except MissionError as e:
        raise MissionFileError(args.area, area.source, e.what, e.hint) from None


def _route(
    mission: Mission,
    ws: Workspace,
    result: SurveyResult,
    camera: CameraCalc,
) -> Mission:
    """Take-off, the survey's items and RTL, the legs from home and back routed around the zones."""
    from ..mission import Entry, MissionItem, deg_e7
    from ..planning.missions import route_mission
    from ..planning.planners import Planner
    from ..vocabulary import Command, Frame

    lat, lon = mission.home
    take_off = MissionItem(
        Command.NAV_TAKEOFF,
        Frame.GLOBAL_RELATIVE_ALT_INT,
        deg_e7(lat),
        deg_e7(lon),
        camera.distance_to_surface_m,  # above home: the command's cameras are relative
        param4=math.nan,
    )
    entries: list[Entry] = [Entry(take_off, "take-off")]
    entries += [Entry(it, f"{_SURVEY_LABEL}{k}") for k, it in enumerate(result.items)]
    entries.append(Entry(MissionItem(Command.NAV_RETURN_TO_LAUNCH, Frame.MISSION), "RTL"))
    route = route_mission(
        replace(mission, entries=tuple(entries)), Planner("shortest"), workspace=ws
    )
    return route.mission


def _as_survey(
    mission: Mission,
    area: SurveyArea,
    camera: CameraCalc,
    options: SurveyOptions,
    result: SurveyResult,
    sensor: dict[str, Any] | None,
) -> Mission:
    """``mission`` with the survey's items grouped under a QGC survey of its parameters.

    A ``.plan`` then keeps that survey in ``uavPlanner.surveys`` (:mod:`~uav_planner.io.qgc_plan`),
    so that it reads back as a survey and ``plan`` replans it with its camera around other
    zones. A QGC survey is one polygon without holes: an area of several parts or with holes
    stays plain items.
    """
    from ..io.qgc_items import survey_complex_item
    from ..mission import ComplexItem

    (outer, holes), *more = area.polygons
    where = [k for k, e in enumerate(mission.entries) if e.label.startswith(_SURVEY_LABEL)]
    if more or holes or where != list(range(where[0], where[0] + len(result.items))):
        return mission
    flown = replace(options, angle_deg=result.angle_deg)
    doc = survey_complex_item(
        outer, camera, flown, result.items, shots=result.photo_count, sensor=sensor
    )
    group = len(mission.complex_items)
    entries = list(mission.entries)
    entries[where[0] : where[-1] + 1] = [replace(entries[k], group=group) for k in where]
    survey = ComplexItem("survey", "the survey", json.dumps(doc), replanned=True)
    return replace(mission, entries=tuple(entries), complex_items=(*mission.complex_items, survey))


def _flavour(args: argparse.Namespace, mission: Mission) -> Flavour:
    """``--firmware``, else the area plan's firmware type, else ArduPilot."""
    from ..mission import DEFAULT_FLAVOUR

    if args.firmware:
        return Flavour(args.firmware)
    if mission.info.firmware_type is not None:
        return Flavour.of_autopilot(mission.info.firmware_type)
    return DEFAULT_FLAVOUR


def _summary(
    r: SurveyResult, mission: Mission, area: SurveyArea, written: list[str]
) -> dict[str, Any]:
    return {
        "area": area.source,
        "mission": mission.name,
        "coverage": r.coverage,
        "spacing_coverage": r.spacing_coverage,
        "free_area_m2": r.free_area_m2,
        "photos": r.photo_count,
        "length_m": r.length_m,
        "flight_time_s": r.flight_time_s,
        "transects": r.transect_count,
        "cells": r.cell_count,
        "angle_deg": r.angle_deg,
        "planning_time_s": r.planning_time_s,
        "items": len(mission.entries),
        "no_fly_zones": len(mission.no_fly) + len(mission.no_fly_circles),
        "clearance_m": mission.clearance_m,
        "outputs": written,
    }


def add_survey(sub: Commands) -> None:
    """Add ``survey``."""
    from ..planning.survey import DEFAULT_SPEED_M_S, SurveyOptions

    defaults = SurveyOptions()
    p = command(
        sub,
        "survey",
        "plan a camera survey of an area around its no-fly zones and write the mission",
        _cmd_survey,
    )
    p.add_argument(
        "area",
        help="a GeoJSON Polygon/MultiPolygon (Feature or FeatureCollection, with no-fly zones "
        "beside it) or a .plan (its survey's polygon, else its geofence polygon)",
    )
    add_no_fly_option(p)
    p.add_argument(
        "--clearance",
        type=NON_NEGATIVE,
        metavar="M",
        help="clearance from the zones and the fence, m (default: the file's, else 5)",
    )
    p.add_argument(
        "--home",
        type=latlon,
        metavar="LAT,LON",
        help="LAT,LON of home and the take-off, degrees (default: a .plan's home, a GeoJSON "
        "start Point, else the area's first vertex)",
    )
    p.add_argument(
        "--firmware",
        choices=[f.value for f in Flavour],
        help="autopilot conventions of the mission written (default: the .plan's, else ardupilot)",
    )
    p.add_argument(
        "-o",
        "--out",
        type=file_type(*OUT_SUFFIXES),
        metavar="OUT",
        help="write the mission: .plan or .waypoints (default: write nothing)",
    )
    p.add_argument(
        "--png",
        type=file_type(".png"),
        metavar="FILE",
        help="write a figure of the pattern, zones and photo footprints (default: none)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    g = p.add_argument_group("camera (QGroundControl's CameraCalc)")
    for dest, unit, what in (
        ("sensor_width", "MM", "sensor width, mm"),
        ("sensor_height", "MM", "sensor height, mm"),
        ("image_width", "PX", "image width, pixels"),
        ("image_height", "PX", "image height, pixels"),
        ("focal_length", "MM", "focal length, mm"),
    ):
        g.add_argument(
            _flag(dest), type=POSITIVE, metavar=unit, help=f"{what} (default: none, a --spacing)"
        )
    g.add_argument("--portrait", action="store_true", help="the image's long side along the flight")
    g.add_argument(
        "--frontal-overlap",
        type=_PERCENT,
        default=DEFAULT_OVERLAP_PCT,
        metavar="PCT",
        help="overlap of consecutive photos along a transect, %%",
    )
    g.add_argument(
        "--side-overlap",
        type=_PERCENT,
        default=DEFAULT_OVERLAP_PCT,
        metavar="PCT",
        help="overlap of neighbouring transects, %%",
    )
    g.add_argument(
        "--altitude",
        type=ALTITUDE,
        metavar="M",
        help=f"distance to the surface, m above home (default: {DEFAULT_DISTANCE_M:g}, or from "
        "--gsd)",
    )
    g.add_argument(
        "--gsd",
        type=POSITIVE,
        metavar="CM_PX",
        help="ground sample distance, cm/pixel, with a sensor, instead of --altitude "
        "(default: from --altitude)",
    )
    g.add_argument(
        "--spacing",
        type=POSITIVE,
        metavar="M",
        help="a manual camera: distance between transects, m (default: none, the sensor's)",
    )
    g.add_argument(
        "--trigger-distance",
        type=NON_NEGATIVE,
        metavar="M",
        help="with --spacing: distance flown between photos, m; 0 takes none (default: 0)",
    )
    s = p.add_argument_group("pattern (QGroundControl's survey options)")
    s.add_argument(
        "--angle",
        type=number(float, -360.0, high=360.0),
        metavar="DEG",
        help="transect angle, degrees clockwise from north (default: chosen by measurement, "
        "the shortest flight)",
    )
    s.add_argument(
        "--turnaround",
        type=NON_NEGATIVE,
        default=defaults.turnaround_m,
        metavar="M",
        help="turnaround distance beyond each transect's ends, m (shorter where a zone or the "
        "fence is nearer)",
    )
    s.add_argument(
        "--alternate-transects",
        action="store_true",
        help="fly every other transect, the rest on the way back",
    )
    s.add_argument(
        "--trigger-in-turnaround",
        action=argparse.BooleanOptionalAction,
        default=defaults.trigger_in_turnaround,
        help="keep the camera triggering through the turnarounds (default: on)",
    )
    s.add_argument(
        "--hover-and-capture",
        action="store_true",
        help="stop and take each photo (multirotors)",
    )
    s.add_argument("--refly-90", action="store_true", help="fly the area again at the angle + 90°")
    s.add_argument(
        "--speed",
        type=POSITIVE,
        default=DEFAULT_SPEED_M_S,
        metavar="M_S",
        help="ground speed of the flight-time estimate, m/s",
    )
    add_zone_options(p)
