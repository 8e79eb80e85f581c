"""``validate`` and ``plan``: check mission files, route them, write and upload the routes."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import UavPlannerError
from ..geometry.workspace import Workspace
from ..io import add_no_fly, check_start_goal, read_mission
from ..io.checks import file_name
from ..io.outputs import check_outputs
from ..items import RouteStyle
from ..mission import DEFAULT_FLAVOUR, FinalAction, Flavour
from ..options import (
    FRACTION,
    ITERATIONS,
    NON_NEGATIVE,
    PLANNING,
    POSITIVE,
    SEED,
    SPACING,
    STEP,
    latlon,
    rewire_radius,
)
from .common import (
    WEIGHTS_HELP,
    Commands,
    add_fence_near_route,
    add_no_fly_option,
    add_report,
    add_vehicle_options,
    add_zone_options,
    airframe_of,
    command,
    file_type,
    flight_of,
    read_zones,
)
from .link import (
    add_link_options,
    connect_vehicle,
    note_printer,
    progress_bar,
    time_left,
    transfer_callback,
)

if TYPE_CHECKING:
    from ..airspace import AirspaceReport, UasZone
    from ..mavlink.upload import UploadReport
    from ..mission import Mission
    from ..planning.over_zones import VerticalZones
    from ..planning.planners import Planner
    from ..planning.result import PlanResult
    from ..planning.route_report import MissionRoute
    from ..terrain import Terrain, TerrainOptions, TerrainReport
    from ..viz.profile import VerticalProfile


def _validate_one(
    path: str, zones: tuple[UasZone, ...], args: argparse.Namespace
) -> tuple[dict[str, Any], list[str]]:
    """One file's summary: the JSON object and the text lines, both naming the file.

    With ``zones``, the zone report comes first and the summary is of the mission with the
    applied zones in it.
    """
    mission = read_mission(path, goal=args.goal)
    for extra in args.no_fly or ():
        mission = add_no_fly(mission, extra)
    if mission.entries:
        return _validate_whole(path, mission, zones, args)
    ws = check_start_goal(Path(path), mission, goal_given=args.goal is not None)
    report = None
    lines: list[str] = []
    if zones:
        from ..airspace import assess

        report = assess(zones, mission, flight_of(args, mission))
        mission = report.mission()
        lines = report.lines()
        ws = Workspace.from_mission(mission)
    facts = ws.summary(ws.mission_query(mission))
    summary = {
        "file": path,
        "mission": mission.name,
        **facts.to_dict(),
        "altitude_m": mission.altitude_m,
    }
    add_report(summary, report)
    lines.append(
        f"{file_name(path)}: {mission.name}: fence {facts.fence_area_m2 / 1e6:.3f} km², "
        f"{facts.no_fly_zones} no-fly zones, free {100 * facts.free_fraction:.1f} %, "
        f"clearance {facts.clearance_m:g} m, start→goal {facts.straight_line_m:.1f} m "
        f"({'in sight' if facts.start_sees_goal else 'blocked'})"
    )
    return summary, lines


def _validate_whole(
    path: str, mission: Mission, zones: tuple[UasZone, ...], args: argparse.Namespace
) -> tuple[dict[str, Any], list[str]]:
    """:func:`_validate_one` for a whole mission: its items and which legs cross a zone."""
    from ..errors import MissionError, MissionFileError
    from ..planning.missions import check_legs

    report = None
    if zones:
        from ..airspace import assess

        report = assess(zones, mission, flight_of(args, mission))
        mission = report.mission()
    airframe = airframe_of(args, mission.info.vehicle_type, mission.info.firmware_type)
    try:
        reports, warnings = check_legs(mission, airframe=airframe)
    except MissionError as e:
        raise MissionFileError.wrap(Path(path), e) from None
    crossing = [r for r in reports if r.status != "kept"]
    summary: dict[str, Any] = {
        "file": path,
        "mission": mission.name,
        "format": mission.info.format,
        "items": len(mission.entries),
        "complex_items": [c.kind for c in mission.complex_items],
        "firmware_type": mission.info.firmware_type,
        "vehicle_type": mission.info.vehicle_type,
        "no_fly_zones": len(mission.no_fly) + len(mission.no_fly_circles),
        "clearance_m": mission.clearance_m,
        "clearance_source": mission.clearance_source,
        "legs": [r.to_dict() for r in reports],
        "crossing": len(crossing),
        "warnings": warnings,
    }
    add_report(summary, report)
    lines = [*(report.lines() if report is not None else []), *warnings]
    lines += [f"{file_name(path)}: {r.line()}" for r in crossing]
    complex_text = (
        f" ({', '.join(c.kind for c in mission.complex_items)})" if mission.complex_items else ""
    )
    lines.append(
        f"{file_name(path)}: {mission.name}: {len(mission.entries)} items{complex_text}, "
        f"{len(reports)} legs, {len(crossing)} crossing a zone; "
        f"{summary['no_fly_zones']} no-fly zones, clearance {mission.clearance_m:g} m "
        f"({mission.clearance_source})"
    )
    return summary, lines


def _cmd_validate(args: argparse.Namespace) -> int:
    zones = read_zones(args)
    summaries: list[dict[str, Any]] = []
    for path in args.missions:
        try:
            summary, lines = _validate_one(path, zones, args)
        except (UavPlannerError, OSError) as e:  # one line per bad file; the others still checked
            print(f"uav-planner validate: error: {file_name(str(e))}", file=sys.stderr)
            summaries.append({"file": path, "error": str(e)})
            continue
        summaries.append(summary)
        if not args.json:
            print("\n".join(lines))
    invalid = sum("error" in s for s in summaries)
    if args.json:
        print(
            json.dumps(
                {"missions": summaries, "valid": len(summaries) - invalid, "invalid": invalid}
            )
        )
    return 2 if invalid else 0


def _plan_drawn(
    args: argparse.Namespace, planner: Planner, mission: Mission, ws: Workspace
) -> tuple[PlanResult, AirspaceReport | None]:
    """Plan (among the ``--zones`` that apply), then write ``--record`` and ``--plot``.

    ``ws`` is ``mission``'s workspace, planned in while no zone is added to the mission.

    Raises
    ------
    OptionsError
        The set-up spent the whole ``--time-budget``.
    """
    from ..planning.search import Status

    recorder = None

    def plan(target: Mission) -> PlanResult:
        nonlocal recorder
        if recorder is not None:  # replanned for a longer flight window: only the last is kept
            recorder.discard()
        if args.record:
            from ..viz.record import RerunRecorder

            recorder = RerunRecorder(args.record, planner.name)
        with recorder or contextlib.nullcontext():  # an exception leaves no recording
            return planner.plan(
                target, observer=recorder, workspace=ws if target is mission else None
            )

    report = None
    # Without a path there is nothing to record or plot: no file is written. The plot comes
    # before the recording is put in place, so that a failure of either leaves neither.
    try:
        if zones := read_zones(args):
            from ..airspace import plan_in_airspace

            flight = flight_of(args, mission)
            result, report = plan_in_airspace(
                plan, zones, mission, flight, duration_given=args.duration_min is not None
            )
        else:
            result = plan(mission)
        if result.search.status is Status.BUDGET_SPENT:
            from ..planning.result import budget_spent

            raise budget_spent(args.time_budget, result.setup)
        if args.plot and result.success:
            from ..viz.plot import plot_plan

            plot_plan(result, args.plot, airspace=report)
        if recorder is not None and result.success:
            if report is not None:
                recorder.log_airspace(report, result.workspace.frame)
            done, recorder = recorder, None
            try:
                done.finish(result)
            except BaseException:
                if args.plot:
                    Path(args.plot).unlink(missing_ok=True)
                raise
    finally:
        if recorder is not None:
            recorder.discard()
    return result, report


def _cmd_plan(args: argparse.Namespace) -> int:
    from ..errors import PlanningError
    from ..io.export import write_mission
    from ..planning.planners import Planner, PlannerOptions
    from ..planning.smoothing import SmoothingOptions

    # Before anything is read or planned, so that a bad output costs nothing and writes nothing.
    check_outputs(
        {"the mission file": args.mission, "--weights": args.weights}
        | {f"--zones {z}": z for z in args.zones or ()}
        | {f"--no-fly {z}": z for z in args.no_fly or ()}
        | {f"--terrain {z}": z for z in args.terrain or ()},
        {
            "--out": args.out,
            "--record": args.record,
            "--plot": args.plot,
            "--profile": args.profile,
        },
    )
    mission = read_mission(
        args.mission, goal=args.goal, clearance_m=args.clearance, altitude_m=args.altitude
    )
    for path in args.no_fly or ():
        mission = add_no_fly(mission, path)
    # The parser has range-checked every option, so these cannot refuse them.
    options = PlannerOptions(
        iterations=args.iterations,
        step_m=args.step,
        rewire_radius_m=args.rewire_radius,
        time_budget_s=args.time_budget,
        stop_at_first=args.first_solution,
        exact_floor=args.exact_floor,
        alpha=args.alpha,
        smoothing=SmoothingOptions(
            turn_radius_m=args.turn_radius,
            acceptance_radius_m=args.acceptance_radius,
            waypoint_spacing_m=args.waypoint_spacing,
        ),
    )
    weights = Path(args.weights) if args.weights else None
    planner = Planner(args.planner, options, seed=args.seed, weights=weights)
    if mission.entries:
        return _plan_whole(args, planner, mission)
    given = [
        flag
        for flag, on in (
            ("--terrain", args.terrain),
            ("--profile", args.profile),
            ("--vehicle", args.vehicle == "plane"),
        )
        if on
    ]
    if given:
        from ..errors import OptionsError

        raise OptionsError(
            f"{', '.join(given)} shape a whole mission's items: give a .plan or .waypoints "
            "file with its items (not --goal, a local map or a GeoJSON start and goal)"
        )
    ws = check_start_goal(Path(args.mission), mission, goal_given=args.goal is not None)
    result, report = _plan_drawn(args, planner, mission, ws)
    summary = result.to_dict()
    add_report(summary, report)
    if not result.success:
        if args.json:
            print(json.dumps({**summary, "outputs": [], "upload": None}))
        if planner.recipe.solve is not None or result.floor is not None:  # no path exists at all
            raise PlanningError(
                f"{result.planner}: the goal cannot be reached from the start in the free space "
                f"(clearance {result.workspace.clearance_m:g} m); try a smaller --clearance or "
                "another goal"
            )
        raise PlanningError(
            f"{result.planner} found no path in {result.search.iterations} iterations; "
            "try more --iterations, a --time-budget, or a smaller --clearance"
        )
    # An upload shapes the items for the vehicle's own autopilot, from its heartbeat.
    style = RouteStyle(
        FinalAction(args.final_action),
        flavour=Flavour(args.flavour or DEFAULT_FLAVOUR.value),
        speed_m_s=args.speed,
    )
    written = []
    if args.out:
        written.append(write_mission(args.out, result, fence=not args.no_fence, style=style))
    summary["outputs"] = [str(p) for p in (*written, args.record, args.plot) if p]
    from ..mavlink.upload import upload_plan

    summary["upload"], uploaded = _upload(args, upload_plan, result, style=style)
    if args.json:
        print(json.dumps(summary))
    else:
        if report is not None:
            print("\n".join(report.lines()))
        print(
            f"{result.planner}: {summary['path_length_m']:.1f} m (raw {summary['raw_path_length_m']:.1f} m), "
            f"{len(summary['waypoints'])} waypoints, turning {summary['smoothness_rad']:.2f} rad, "
            f"planned in {1000 * result.planning_time_s:.1f} ms"
            + (
                f" (the search found none in {result.search.iterations} iterations: the route "
                "is the exact planner's)"
                if summary["exact_floor"]
                else ""
            )
            + "".join(f"; wrote {file_name(p)}" for p in written)
            + (f"; recorded {args.record}" if args.record else "")
            + (f"; plotted {args.plot}" if args.plot else "")
            + uploaded
        )
    return 0


def _plan_whole(args: argparse.Namespace, planner: Planner, mission: Mission) -> int:
    """``plan`` for a whole mission: route every leg, write the same format, upload, report."""
    from ..io.export import write_routed
    from ..planning.missions import route_mission

    report = None
    terrain = None
    if args.terrain:
        from ..terrain import Terrain

        terrain = Terrain.from_files(args.terrain)
    vertical = None
    if zones := read_zones(args):
        from ..airspace import assess

        report = assess(zones, mission, flight_of(args, mission), terrain=terrain)
        mission = report.mission()
        vertical = _vertical(args, report, mission, terrain)
    airframe = airframe_of(args, mission.info.vehicle_type, mission.info.firmware_type)
    route = route_mission(mission, planner, airframe=airframe, vertical=vertical)
    heights = _terrain(args, route, terrain, vertical) if terrain is not None else None
    if heights is not None:
        route = replace(route, mission=heights[0])
    profile = None if heights is None else heights[2]
    flavour = Flavour(args.flavour) if args.flavour else None
    written = []
    if args.plot:
        from ..viz.plot import plot_route

        plot_route(route, args.plot, airframe)
    if args.record:
        from ..viz.record import record_route

        record_route(route, args.record, airframe, profile)
    notes: list[str] = []
    if args.out:
        out, notes = write_routed(args.out, route.mission, flavour=flavour)
        written.append(out)
    summary = route.to_dict()
    summary["warnings"] += notes
    summary["terrain"] = None if heights is None else heights[1].to_dict()
    add_report(summary, report)
    summary["outputs"] = [str(p) for p in (*written, args.record, args.plot, args.profile) if p]
    from ..mavlink.upload import upload_mission

    summary["upload"], uploaded = _upload(args, upload_mission, route.mission)
    if args.json:
        print(json.dumps(summary))
        return 0
    if report is not None:
        print("\n".join(report.lines()))
    terrain_lines = [] if heights is None else heights[1].lines()
    print(
        "\n".join([*notes, *route.lines(), *terrain_lines])
        + "".join(f"; wrote {file_name(p)}" for p in written)
        + (f"; recorded {args.record}" if args.record else "")
        + (f"; plotted {args.plot}" if args.plot else "")
        + (f"; profile {args.profile}" if args.profile else "")
        + uploaded
    )
    return 0


def _terrain_options(args: argparse.Namespace) -> TerrainOptions:
    """The height band and profile of ``--min-agl``, ``--max-agl`` and the rest."""
    from ..terrain import TerrainOptions
    from ..terrain.options import Profile

    return TerrainOptions(
        min_agl_m=args.min_agl,
        max_agl_m=args.max_agl,
        profile=Profile(args.terrain_profile),
        terrain_frame=args.terrain_frame,
    )


def _vertical(
    args: argparse.Namespace, report: AirspaceReport, mission: Mission, terrain: Terrain | None
) -> VerticalZones | None:
    """The applied zones a leg may pass over (under, ``--allow-under``), over the DEM or flat."""
    from ..mission import GeoCircle
    from ..planning.over_zones import vertical_zones
    from ..terrain.check import home_ground
    from ..terrain.zones import flat_terrain, zone_bands

    if not report.applied:
        return None
    ground = terrain
    if ground is None:
        shapes = [s for d in report.applied for v in d.volumes for s in v.shapes]
        points = [mission.home] + [(e.item.lat, e.item.lon) for e in mission.entries
                                   if e.item.has_position]  # fmt: skip
        points += [p for s in shapes for p in ((s.center,) if isinstance(s, GeoCircle) else s)]
        pad = 2_000.0 + max((s.radius_m for s in shapes if isinstance(s, GeoCircle)), default=0.0)
        ground = flat_terrain(mission.home_amsl_m, points, pad)
    bands = [
        b for d in report.applied for b in zone_bands(replace(d.zone, volumes=d.volumes), ground)
    ]
    return vertical_zones(
        mission, bands, ground, home_ground(mission, ground), _terrain_options(args),
        allow_under=args.allow_under, margin_m=args.vertical_margin,
    )  # fmt: skip


def _terrain(
    args: argparse.Namespace,
    route: MissionRoute,
    terrain: Terrain,
    vertical: VerticalZones | None,
) -> tuple[Mission, TerrainReport, VerticalProfile | None]:
    """``route``'s mission with safe heights over ``--terrain``, and its vertical profile.

    The legs over (under) a zone keep its ceiling (floor) and the margin (``route.passed``).
    The profile, for ``--profile`` (drawn here) and ``--record``, shows the zone bands.
    """
    from ..terrain import apply_terrain

    mission, report = apply_terrain(
        route.mission, terrain, _terrain_options(args), zones=route.passed,
        clearance_m=route.clearance_m, zone_margin_m=args.vertical_margin,
    )  # fmt: skip
    if not (args.profile or args.record):
        return mission, report, None
    from ..viz.profile import plot_profile, profile_along

    bands = [b for v in (vertical.bands.values() if vertical else ()) for b in v]
    profile = profile_along(
        mission, terrain, report.home_ground_m, args.min_agl, args.max_agl,
        tuple(dict.fromkeys(bands)),
    )  # fmt: skip
    if args.profile:
        plot_profile(profile, args.profile, title=mission.name)
    return mission, report, profile


def _upload(
    args: argparse.Namespace, upload: Callable[..., UploadReport], route: object, **extra: Any
) -> tuple[dict[str, Any] | None, str]:
    """Upload ``route`` with ``upload`` where ``--upload`` is given: the JSON and the text line.

    ``upload`` is :func:`~uav_planner.mavlink.upload.upload_plan` or
    :func:`~uav_planner.mavlink.upload.upload_mission`; ``extra`` goes to it as it is.
    """
    if not args.connection:
        return None, ""
    import time

    started = time.monotonic()
    with connect_vehicle(args) as vehicle, progress_bar(args, "upload") as bar:
        sent = upload(
            vehicle,
            route,
            fence=not args.no_fence,
            fence_near_route_m=args.fence_near_route,
            progress=transfer_callback(bar),
            timeout_s=time_left(args),
            notify=note_printer(args),
            **extra,
        )
    uploaded = (
        f"; uploaded to {args.connection} ("
        + ", ".join(f"{n} {k}" for k, n in sent.counts.items())
        + f" items, {sent.flavour}, verified)"
    )
    return sent.to_dict(args.connection, seconds=time.monotonic() - started), uploaded


def add_validate(sub: Commands) -> None:
    """Add ``validate``."""
    text = "check mission files and summarise each"
    p = command(sub, "validate", text, _cmd_validate)
    p.add_argument(
        "missions", nargs="+", metavar="MISSION", help=".plan, .geojson or local-map .json files"
    )
    p.add_argument(
        "--goal", type=latlon, help="LAT,LON, degrees, for every file (default: each file's goal)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_no_fly_option(p)
    add_zone_options(p)
    add_vehicle_options(p)


def add_plan(sub: Commands) -> None:
    """Add ``plan``."""
    from ..io.export import OUTPUT_SUFFIXES

    p = command(sub, "plan", "route a mission around its no-fly zones and write it", _cmd_plan)
    p.add_argument(
        "mission", help="a .plan, .waypoints (QGC WPL 110), .geojson or local-map .json file"
    )
    add_no_fly_option(p)
    PLANNING["--planner"].add_to(p)
    p.add_argument("--iterations", type=ITERATIONS, default=1000, help="RRT* iterations")
    p.add_argument(
        "--step", type=STEP, help="steering step, m, at least 0.1 (default: 10 grid cells)"
    )
    p.add_argument(
        "--rewire-radius",
        type=rewire_radius,
        help="rewiring radius, m (at least 0.1) or 'auto' (default: the step)",
    )
    p.add_argument("--seed", type=SEED, default=0, help="random seed")
    PLANNING["--time-budget"].add_to(p)
    p.add_argument("--first-solution", action="store_true", help="stop at the first path found")
    p.add_argument(
        "--no-exact-floor",
        dest="exact_floor",
        action="store_false",
        help="when a sampling planner finds no path, say so instead of taking the exact "
        "planner's route (default: take it)",
    )
    p.add_argument("--alpha", type=FRACTION, default=0.5, help="weight of the learned heatmap")
    p.add_argument("--weights", help=WEIGHTS_HELP)
    p.add_argument("--goal", type=latlon, help="LAT,LON, degrees (default: the file's goal)")
    for flag in ("--clearance", "--altitude", "--turn-radius"):
        PLANNING[flag].add_to(p)
    p.add_argument(
        "--waypoint-spacing",
        type=SPACING,
        help="longest leg between waypoints, m, at least 0.5 and twice the acceptance radius "
        "(default: no extra waypoints)",
    )
    PLANNING["--acceptance-radius"].add_to(p)
    p.add_argument(
        "--speed",
        type=POSITIVE,
        metavar="M_S",
        help="ground speed, m/s, sent as a DO_CHANGE_SPEED item after the take-off "
        "(default: the vehicle's own)",
    )
    PLANNING["--final-action"].add_to(p)
    p.add_argument(
        "--flavour",
        choices=[f.value for f in Flavour],
        help="autopilot conventions of the written file (default: the input file's, else "
        f"{DEFAULT_FLAVOUR.value}; uploads follow the vehicle's heartbeat)",
    )
    p.add_argument("--no-fence", action="store_true", help="leave the geofence out of a .plan")
    add_fence_near_route(p)
    p.add_argument(
        "--out",
        type=file_type(*OUTPUT_SUFFIXES),
        help="write the route: .plan, .waypoints or .geojson (default: write nothing)",
    )
    p.add_argument(
        "--record",
        type=file_type(".rrd"),
        help="write a rerun recording (.rrd); a plane's holds the track its firmware flies "
        "(default: none)",
    )
    p.add_argument(
        "--plot",
        type=file_type(".png"),
        help="write a PNG figure; a plane's shows the track its firmware flies (default: none)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _add_terrain_options(p)
    add_vehicle_options(p)
    add_zone_options(p)
    add_link_options(p, "--upload", own_output=False)


def _add_terrain_options(p: argparse.ArgumentParser) -> None:
    """``--terrain`` and the height band of a whole mission over the ground."""
    from ..terrain.options import DEFAULT_MAX_AGL_M, DEFAULT_MIN_AGL_M, Profile

    p.add_argument(
        "--terrain",
        nargs="+",
        metavar="DEM",
        help="elevation data: GeoTIFF DEMs (any CRS; the terrain extra) or SRTM .hgt tiles; "
        "every leg then keeps --min-agl to --max-agl above the ground (default: none, flat "
        "ground at home)",
    )
    p.add_argument(
        "--min-agl",
        type=NON_NEGATIVE,
        default=DEFAULT_MIN_AGL_M,
        help="lowest height above the ground along every leg, m (with --terrain; and over "
        "the --zones a leg passes over, with or without it)",
    )
    p.add_argument(
        "--max-agl",
        type=POSITIVE,
        default=DEFAULT_MAX_AGL_M,
        help="highest height above the ground along every leg, m (with --terrain; the EU "
        "open category's 120 m): a leg passes over a --zones zone only below it",
    )
    p.add_argument(
        "--terrain-profile",
        choices=[v.value for v in Profile],
        default=Profile.FOLLOW.value,
        help="follow the ground, or hold constant AMSL heights where the band allows (with "
        "--terrain)",
    )
    p.add_argument(
        "--terrain-frame",
        action="store_true",
        help="ArduPilot: write every item in the terrain frame, with --terrain; PX4 always gets "
        "AMSL heights (default: keep each item's frame)",
    )
    p.add_argument(
        "--allow-under",
        action="store_true",
        help="a leg may pass under a zone's floor (with --zones), as it may pass over a zone's "
        "ceiling, when that is shorter in flight time than around it (default: over or around)",
    )
    p.add_argument(
        "--profile",
        type=file_type(".png"),
        help="write the vertical profile (ground, route, AGL band) as a PNG, with --terrain "
        "(default: none)",
    )
