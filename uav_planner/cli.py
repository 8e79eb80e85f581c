"""The ``uav-planner`` command line: a thin layer over the Python API.

Every sub-command is a ``_cmd_<name>(args) -> int`` function and an ``_add_<name>(sub)`` parser
registered in :func:`build_parser`; the parser range-checks every option. Every failure prints one
line on stderr, never a traceback, and exits 2 for bad input, 1 for a runtime failure (see
:func:`main`).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from . import __version__
from .errors import UavPlannerError
from .geometry.workspace import Workspace
from .io import add_no_fly, check_start_goal, load_mission, read_mission
from .io.checks import file_name
from .mission import DEFAULT_FLAVOUR, FinalAction, Flavour
from .options import (
    COMPONENT_ID,
    COUNT,
    FRACTION,
    ITERATIONS,
    LOSS,
    NATURAL,
    NON_NEGATIVE,
    OPEN_FRACTION,
    PLANNING,
    POSITIVE,
    SEED,
    SPACING,
    STEP,
    SYSTEM_ID,
    WORKERS,
    latlon,
    number,
)
from .shipped import shipped_path
from .vocabulary import MissionType

if TYPE_CHECKING:
    from datetime import datetime

    from .airspace import AirspaceReport, Flight, UasZone
    from .mavlink.client import Vehicle
    from .mavlink.upload import UploadReport
    from .mission import Mission
    from .planning.planners import Planner, PlanResult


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
        from .airspace import assess

        report = assess(zones, mission, _flight(args, mission))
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
    _add_report(summary, report)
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
    from .errors import MissionError, MissionFileError
    from .planning.missions import check_legs

    report = None
    if zones:
        from .airspace import assess

        report = assess(zones, mission, _flight(args, mission))
        mission = report.mission()
    try:
        reports, warnings = check_legs(mission)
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
    _add_report(summary, report)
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
    zones = _read_zones(args)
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


def _radius(text: str) -> float | str:
    if text == "auto":
        return text
    try:
        return STEP(text)
    except argparse.ArgumentTypeError as e:
        raise argparse.ArgumentTypeError(f"{e}, or 'auto'") from None


def _same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name one file: the same inode if both exist, else the same path."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return a.resolve() == b.resolve()


def _check_outputs(inputs: dict[str, str | None], outputs: dict[str, str | None]) -> None:
    """Refuse, before any work, output files that cannot be written or would destroy an input.

    Parameters
    ----------
    inputs
        What the command reads, by the name a user knows it by (``"the mission"``, ``"--weights"``).
    outputs
        The files it writes, by option (``"--out"``); ``None`` where not given.

    Raises
    ------
    OutputError
        An output is a folder, cannot be created (a parent is a file, a name over 255 bytes, no
        permission), or is an input or another output of the same command (symbolic and hard
        links included).
    """
    from .errors import OutputError
    from .io.atomic import unwritable

    seen: list[tuple[str, Path]] = [(name, Path(v)) for name, v in inputs.items() if v]
    n_inputs = len(seen)
    for flag, value in outputs.items():
        if not value:
            continue
        path = Path(value)
        if (why := unwritable(path)) is not None:
            raise OutputError(path, f"{flag} cannot be written: {why}")
        for k, (name, other) in enumerate(seen):
            if _same_file(path, other):
                what = "input" if k < n_inputs else "output"
                raise OutputError(
                    path, f"{flag} would overwrite {name} (the {what}); name another file"
                )
        seen.append((flag, path))


def _check_folder(flag: str, folder: str | None, first_file: str) -> None:
    """Refuse an output folder that is a file or cannot be written (``first_file`` goes in it)."""
    from .errors import OutputError

    if folder and Path(folder).exists() and not Path(folder).is_dir():
        raise OutputError(folder, f"{flag} cannot be written: it is a file, not a folder")
    if folder:
        _check_outputs({}, {flag: str(Path(folder) / first_file)})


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
    from .planning.search import Status

    recorder = None

    def plan(target: Mission) -> PlanResult:
        nonlocal recorder
        if recorder is not None:  # replanned for a longer flight window: only the last is kept
            recorder.discard()
        if args.record:
            from .viz.record import RerunRecorder

            recorder = RerunRecorder(args.record, planner.name)
        with recorder or contextlib.nullcontext():  # an exception leaves no recording
            return planner.plan(
                target, observer=recorder, workspace=ws if target is mission else None
            )

    report = None
    # Without a path there is nothing to record or plot: no file is written. The plot comes
    # before the recording is put in place, so that a failure of either leaves neither.
    try:
        if zones := _read_zones(args):
            from .airspace import plan_in_airspace

            flight = _flight(args, mission)
            result, report = plan_in_airspace(
                plan, zones, mission, flight, duration_given=args.duration_min is not None
            )
        else:
            result = plan(mission)
        if result.search.status is Status.BUDGET_SPENT:
            from .planning.planners import budget_spent

            raise budget_spent(args.time_budget, result.setup)
        if args.plot and result.success:
            from .viz.plot import plot_plan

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
    from .errors import PlanningError
    from .io.export import write_mission
    from .planning.planners import Planner, PlannerOptions
    from .planning.smoothing import SmoothingOptions

    # Before anything is read or planned, so that a bad output costs nothing and writes nothing.
    _check_outputs(
        {"the mission file": args.mission, "--weights": args.weights}
        | {f"--zones {z}": z for z in args.zones or ()}
        | {f"--no-fly {z}": z for z in args.no_fly or ()},
        {"--out": args.out, "--record": args.record, "--plot": args.plot},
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
    ws = check_start_goal(Path(args.mission), mission, goal_given=args.goal is not None)
    result, report = _plan_drawn(args, planner, mission, ws)
    summary = result.to_dict()
    _add_report(summary, report)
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
    final = FinalAction(args.final_action)
    flavour = Flavour(args.flavour or DEFAULT_FLAVOUR.value)
    written = []
    uploaded = ""
    if args.out:
        written.append(
            write_mission(
                result,
                args.out,
                fence=not args.no_fence,
                final_action=final,
                flavour=flavour,
                speed_m_s=args.speed,
            )
        )
    summary["outputs"] = [str(p) for p in (*written, args.record, args.plot) if p]
    summary["upload"] = None
    if args.connection:
        import time

        from .mavlink.upload import upload_plan

        started = time.monotonic()
        with _connect(args) as vehicle, _progress_bar(args, "upload") as bar:
            sent = upload_plan(
                vehicle,
                result,
                fence=not args.no_fence,
                final_action=final,
                fence_near_route_m=args.fence_near_route,
                speed_m_s=args.speed,
                progress=_transfer_callback(bar),
                timeout_s=_time_left(args),
                notify=_note_printer(args),
            )
        summary["upload"] = _upload_report(
            args.connection, sent, seconds=time.monotonic() - started
        )
        uploaded = (
            f"; uploaded to {args.connection} ("
            + ", ".join(f"{n} {k}" for k, n in sent.counts.items())
            + f" items, {sent.flavour}, verified)"
        )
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
    from .io.export import write_routed
    from .planning.missions import route_mission

    report = None
    if zones := _read_zones(args):
        from .airspace import assess

        report = assess(zones, mission, _flight(args, mission))
        mission = report.mission()
    route = route_mission(mission, planner)
    flavour = Flavour(args.flavour) if args.flavour else None
    written = []
    if args.plot:
        from .viz.plot import plot_route

        plot_route(route, args.plot)
    if args.record:
        from .viz.record import record_route

        record_route(route, args.record)
    notes: list[str] = []
    if args.out:
        out, notes = write_routed(route.mission, args.out, flavour=flavour)
        written.append(out)
    summary = route.to_dict()
    summary["warnings"] += notes
    _add_report(summary, report)
    summary["outputs"] = [str(p) for p in (*written, args.record, args.plot) if p]
    summary["upload"] = None
    uploaded = ""
    if args.connection:
        import time

        from .mavlink.upload import upload_mission

        started = time.monotonic()
        with _connect(args) as vehicle, _progress_bar(args, "upload") as bar:
            sent = upload_mission(
                vehicle,
                route.mission,
                fence=not args.no_fence,
                fence_near_route_m=args.fence_near_route,
                progress=_transfer_callback(bar),
                timeout_s=_time_left(args),
                notify=_note_printer(args),
            )
        summary["upload"] = _upload_report(
            args.connection, sent, seconds=time.monotonic() - started
        )
        uploaded = (
            f"; uploaded to {args.connection} ("
            + ", ".join(f"{n} {k}" for k, n in sent.counts.items())
            + f" items, {sent.flavour}, verified)"
        )
    if args.json:
        print(json.dumps(summary))
        return 0
    if report is not None:
        print("\n".join(report.lines()))
    print(
        "\n".join([*notes, *route.lines()])
        + "".join(f"; wrote {file_name(p)}" for p in written)
        + (f"; recorded {args.record}" if args.record else "")
        + (f"; plotted {args.plot}" if args.plot else "")
        + uploaded
    )
    return 0


def _read_zones(args: argparse.Namespace) -> tuple[UasZone, ...]:
    """Every zone of the ``--zones`` files; the airspace options need at least one file."""
    from .io.zones import ZoneBudget, load_zones

    if not args.zones:
        given = [
            flag
            for flag, value in (
                ("--at", args.at),
                ("--duration-min", args.duration_min),
                ("--authorised", args.authorised),
                ("--accept-conditional", args.accept_conditional),
            )
            if value
        ]
        if given:
            from .errors import OptionsError

            raise OptionsError(f"{', '.join(given)} weigh zones: give them with --zones FILE")
        return ()
    budget = ZoneBudget(Path(args.zones[0]))  # the limits hold for all the files together
    return tuple(z for path in args.zones for z in load_zones(path, budget))


def _flight(args: argparse.Namespace, mission: Mission) -> Flight:
    from .airspace import flight_for

    return flight_for(
        mission,
        start=args.at,
        duration_s=None if args.duration_min is None else 60.0 * args.duration_min,
        margin_m=args.vertical_margin,
        authorised=args.authorised or (),
        accept_conditional=args.accept_conditional,
    )


def _add_report(summary: dict[str, Any], report: AirspaceReport | None) -> None:
    """Add the zone report to a command's JSON: ``zones`` and ``airspace`` (window, band, notes)."""
    if report is not None:
        facts = report.to_dict()
        summary["zones"] = facts.pop("zones")
        summary["airspace"] = facts


DEFAULT_MISSION = shipped_path("missions", "default.plan")
"""The bundled default mission (package data; the checkout's in a source tree)."""


DEMO_FENCE_NEAR_ROUTE_M = 150.0
"""The demo sends the zones within this many metres of the route when the whole fence would not
fit the simulated vehicle, metres."""


def _cmd_demo(args: argparse.Namespace) -> int:
    import time

    from .autopilots import storage
    from .errors import PlanningError
    from .io.export import write_mission
    from .items import fence_items
    from .mavlink.discovery import connect
    from .mavlink.upload import upload_plan
    from .planning.planners import Planner
    from .sim.flight import check_flight
    from .sim.vehicle import SimConfig, SimVehicle
    from .viz.plot import plot_plan
    from .viz.record import RerunRecorder

    out = Path(args.out)
    _check_folder("--out", args.out, "route.plan")
    _check_outputs(
        {"--mission": args.mission},
        {f"--out's {name}": str(out / name) for name in ("route.plan", "route.rrd", "route.png")},
    )
    mission = load_mission(args.mission)
    planner = Planner(args.planner, seed=args.seed)
    with RerunRecorder(out / "route.rrd", planner.name) as recorder:
        result = planner.plan(mission, observer=recorder)
    if not result.success:
        recorder.discard()
        raise PlanningError(f"{planner.name} found no path for {file_name(args.mission)}")
    recorder.finish(result)
    write_mission(result, out / "route.plan")
    plot_plan(result, out / "route.png")
    print(
        f"planned {mission.name!r} with {planner.name}: {result.smoothed.length_m:.1f} m "
        f"(raw {result.raw.length_m:.1f} m, straight line "
        f"{result.query.straight_m:.1f} m) in "
        f"{1000 * result.planning_time_s:.1f} ms, {len(result.smoothed_path)} waypoints"
    )
    print(
        f"wrote {file_name(out / 'route.plan')}, {file_name(out / 'route.rrd')} "
        f"(open: rerun {file_name(out / 'route.rrd')}), {file_name(out / 'route.png')}"
    )
    config = SimConfig(
        home=(mission.home[0], mission.home[1], mission.home_amsl_m),
        speed_m_s=15.0,
        climb_m_s=5.0,
        time_scale=args.time_scale,
        position_rate_hz=20.0,
    )
    sim = SimVehicle("udpin:127.0.0.1:0", config).start()
    try:
        t0 = time.monotonic()
        with connect(sim.client_url, timeout=10) as vehicle:
            # The default mission's 68 fence items overflow ArduPilot SITL's fence storage:
            # send the zones near the route, fitted (--fence-near-route in plan and upload).
            fits = storage(vehicle.flavour).fence_room(fence_items(mission)) is None
            sent = upload_plan(
                vehicle,
                result,
                fence_near_route_m=None if fits else DEMO_FENCE_NEAR_ROUTE_M,
                notify=print,
            )
            print(
                f"uploaded to a simulated {sent.flavour} vehicle on {sim.client_url}: "
                + ", ".join(f"{n} {k}" for k, n in sent.counts.items())
                + f" items, each verified by download ({time.monotonic() - t0:.2f} s)"
            )
            if args.no_fly:
                return 0
            vehicle.arm()
            vehicle.start_mission()
            flight = vehicle.follow(sent.counts["mission"] - 1, timeout_s=args.flight_timeout)
    finally:
        sim.stop()
    check = check_flight(flight, result.workspace)
    print(
        f"simulated flight: {len(check.track)} streamed positions over {check.flown_m:.0f} m, "
        f"items reached {list(check.reached)}; "
        + (
            "every leg inside the fence and clear of every no-fly zone"
            if check.ok
            else f"{len(check.violations)} legs OUTSIDE free space (legs {list(check.violations)})"
        )
    )
    if not check.ok:
        raise PlanningError(
            f"the simulated flight left the free space on {len(check.violations)} legs"
        )
    return 0


def _ompl_installed() -> bool:
    import importlib.util

    return importlib.util.find_spec("ompl") is not None


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench.runner import DEFAULT_MAPS, BenchConfig, category_table, run_bench, write_outputs

    _check_folder("--out", args.out, "runs.csv")
    _check_folder("--record-dir", args.record_dir, "x.rrd")
    config = BenchConfig(
        maps_dir=Path(args.maps) if args.maps else DEFAULT_MAPS,
        out_dir=Path(args.out),
        planners=args.planners.split(",") if args.planners else None,
        runs=args.runs,
        iterations=args.iterations,
        time_budget_s=args.time_budget,
        ompl=_ompl_installed() if args.ompl is None else args.ompl,
        progress=not args.no_progress,
        record_dir=Path(args.record_dir) if args.record_dir else None,
        weights=Path(args.weights) if args.weights else None,
    )
    result = run_bench(config)
    write_outputs(result, config.out_dir)
    print(category_table(result.rows), end="")
    print(
        f"wrote {file_name(config.out_dir / 'runs.csv')}, tables.md and {len(result.maps)} "
        "map figures"
    )
    return 0


# -- MAVLink: upload, download, sim ----------------------------------------------------------


def _progress_bar(args: argparse.Namespace, desc: str) -> Any:
    """A tqdm bar on stderr for large transfers when stderr is a terminal (or ``--progress``)."""
    from tqdm import tqdm

    shown = args.progress or sys.stderr.isatty()
    return tqdm(desc=desc, unit="item", file=sys.stderr, disable=not shown, leave=False)


def _transfer_callback(bar: Any) -> Callable[[int, int], None]:
    def update(done: int, total: int) -> None:
        bar.total = total
        bar.n = done
        bar.refresh()

    return update


def _connect(args: argparse.Namespace) -> Vehicle:
    """Connect as the link options say; ``--timeout`` starts the overall clock here."""
    import time

    from .mavlink.discovery import connect

    args.deadline = None if args.timeout is None else time.monotonic() + args.timeout
    return connect(
        args.connection,
        timeout=10.0 if args.timeout is None else args.timeout,
        signing_key=_passphrase(args),
        step_timeout_s=args.step_timeout,
        retries=args.retries,
        target_system=args.target_system,
        target_component=args.target_component,
        source_system=args.source_system,
        source_component=args.source_component,
    )


def _time_left(args: argparse.Namespace) -> float | None:
    """Seconds left of ``--timeout`` (None without it: each transfer by its own deadline)."""
    import time

    return None if args.deadline is None else args.deadline - time.monotonic()


def _note_printer(args: argparse.Namespace) -> Callable[[str], None]:
    """Print an upload's notes (fits, warnings, the vehicle's STATUSTEXTs) to stderr, one a line."""

    def note(text: str) -> None:
        print(f"uav-planner {args.command}: note: {text}", file=sys.stderr)

    return note


def _upload_sets(
    args: argparse.Namespace,
) -> Callable[[Flavour], tuple[list[tuple[int, list[Any]]], list[str]]]:
    """Read and check ``args.file`` now; the result builds its sets for a vehicle's flavour.

    The file is read by content, as ``plan`` reads it: a mission (``.plan`` or WPL 110) with
    its fence and rally points, or a fence or rally file alone (WPL 110 or MAVProxy's lists).
    Items follow the vehicle's flavour (its heartbeat), whatever the file's layout. Every leg
    that leaves is checked against the geofence that goes with it, from home, before sending.
    """
    from .errors import MissionFileError, OptionsError
    from .geometry.safety import check_items
    from .io import read_item_file
    from .items import fence_items, rally_items, wire_items
    from .mavlink.upload import fence_sets
    from .vocabulary import mission_type_name

    path = Path(args.file)
    parts = args.only or (_UPLOAD_PARTS if args.fence else ("mission",))
    alone = read_item_file(path)
    if alone is not None:
        mt, items = alone
        if args.only is not None and args.only != (mission_type_name(mt),):
            raise MissionFileError(
                path,
                "",
                f"holds {mission_type_name(mt)} items only, so --only {','.join(args.only)} "
                "cannot be sent from it",
                f"give --only {mission_type_name(mt)}, or a .plan",
            )
        return lambda flavour: ([(mt, items)], [])
    near = args.fence_near_route if "fence" in parts else None
    if near is not None and "mission" not in parts:
        raise OptionsError(
            "--fence-near-route fits the fence to the mission's route: add mission to --only"
        )
    mission = read_mission(path, start_goal=False)
    fence = fence_items(mission)
    if "mission" in parts:  # a mission not sent is not checked (its fence still makes a space)
        route = wire_items(mission, Flavour.ARDUPILOT)  # home first: the track starts there
        check_items(
            route,
            fence,
            clearance_m=mission.clearance_m,
            near_items=True,
            autopilot=mission.info.firmware_type,
        )

    def plan_sets(flavour: Flavour) -> tuple[list[tuple[int, list[Any]]], list[str]]:
        items = wire_items(mission, flavour)
        notes: list[str] = []
        extra: list[tuple[int, list[Any]]] = [
            (MissionType.FENCE, fence),
            (MissionType.RALLY, rally_items(mission)),
        ]
        if near is not None:
            extra, notes = fence_sets(mission, items, flavour, fence_near_route_m=near)
        every: dict[str, tuple[int, list[Any]]] = {"mission": (MissionType.MISSION, items)}
        every.update(zip(("fence", "rally"), extra, strict=True))
        return [every[name] for name in parts], notes

    return plan_sets


def _cmd_upload(args: argparse.Namespace) -> int:
    import time

    from .mavlink.upload import upload_checked

    sets_for = _upload_sets(args)
    started = time.monotonic()
    with _connect(args) as vehicle:
        sets, notes = sets_for(vehicle.flavour)
        with _progress_bar(args, "upload") as bar:
            sent = upload_checked(
                vehicle,
                sets,
                notes,
                verify=not args.no_verify,
                progress=_transfer_callback(bar),
                timeout_s=_time_left(args),
                notify=_note_printer(args),
            )
    report = _upload_report(args.connection, sent, seconds=time.monotonic() - started)
    if args.json:
        print(json.dumps(report))
    else:
        done = ", ".join(f"{u['items']} {u['type']} items" for u in report["uploads"])
        check = "" if args.no_verify else ", verified"
        print(f"uploaded {done} to system {report['system']} ({report['flavour']}){check}")
    return 0


def _upload_report(connection: str, sent: UploadReport, *, seconds: float) -> dict[str, Any]:
    """What ``upload --json`` prints, and ``plan --upload --json`` under ``"upload"``."""
    return {
        "connection": connection,
        "system": sent.system,
        "flavour": sent.flavour,
        "uploads": [
            {"type": t, "items": n, "verified": sent.verified} for t, n in sent.counts.items()
        ],
        "notes": list(sent.notes),
        "seconds": round(seconds, 3),
    }


def _cmd_download(args: argparse.Namespace) -> int:
    from .errors import MissionFileError
    from .io.wpl import write_wpl

    out = Path(args.out)
    suffix = out.suffix.lower()
    if suffix not in (".plan", ".waypoints", ".txt"):
        raise MissionFileError(
            out,
            "",
            "downloads are written as .plan (mission, fence and rally) or .waypoints "
            "(QGC WPL 110, one mission type) files",
        )
    if suffix == ".plan" and args.type is not None:
        raise MissionFileError(
            out, "", "a .plan holds the mission, fence and rally points: --type is for .waypoints"
        )
    _check_outputs({}, {"--out": args.out})
    kind = "plan" if suffix == ".plan" else args.type or "mission"
    with _connect(args) as vehicle, _progress_bar(args, f"download {kind}") as bar:
        if suffix == ".plan":
            from .io.export import write_held
            from .mavlink.download import download_held

            held, items, counts = download_held(
                vehicle, progress=_transfer_callback(bar), timeout_s=_time_left(args)
            )
            write_held(out, held, items, vehicle.flavour)
        else:
            items = vehicle.download(
                MissionType[kind.upper()],
                progress=_transfer_callback(bar),
                timeout_s=_time_left(args),
            )
            write_wpl(out, items)
            counts = {kind: len(items)}
        system, flavour = vehicle.target[0], vehicle.flavour.value
    if args.json:
        print(
            json.dumps(
                {
                    "connection": args.connection,
                    "system": system,
                    "flavour": flavour,
                    "downloads": [{"type": k, "items": n} for k, n in counts.items()],
                    "out": str(out),
                }
            )
        )
    else:
        done = ", ".join(f"{n} {k}" for k, n in counts.items())
        print(f"downloaded {done} items from system {system} ({flavour}) to {file_name(out)}")
    return 0


def _cmd_clear(args: argparse.Namespace) -> int:
    kinds = ("mission", "fence", "rally") if args.type == "all" else (args.type,)
    with _connect(args) as vehicle:
        # One MISSION_CLEAR_ALL per list, not one of type ALL: not every autopilot takes ALL.
        for kind in kinds:
            vehicle.clear(MissionType[kind.upper()], timeout_s=_time_left(args))
        system, flavour = vehicle.target[0], vehicle.flavour.value
    if args.json:
        doc = {"connection": args.connection, "system": system, "flavour": flavour}
        print(json.dumps({**doc, "cleared": list(kinds)}))
    else:
        print(f"cleared the {', '.join(kinds)} of system {system} ({flavour})")
    return 0


def _cmd_sim(args: argparse.Namespace) -> int:
    from .mavlink.wire import signing_key
    from .sim.faults import Faults
    from .sim.vehicle import SimConfig, SimVehicle

    faults = Faults(
        drop_in=args.loss, drop_out=args.loss, duplicate=args.duplicate, delay_s=args.delay
    )
    config = SimConfig(
        flavour=Flavour(args.flavour),
        faults=faults,
        seed=args.seed,
        signing_key=signing_key(key) if (key := _passphrase(args)) else None,
        speed_m_s=args.speed,
        time_scale=args.time_scale,
    )
    vehicle = SimVehicle(args.listen, config)
    print(
        f"simulated {args.flavour} vehicle on {args.listen}; connect with {vehicle.client_url}",
        flush=True,
    )
    try:
        vehicle.run(args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        vehicle.stop()
    return 0


def _file(*suffixes: str) -> Callable[[str], str]:
    """An argparse type: a file name ending in one of ``suffixes`` (any case)."""

    def parse(text: str) -> str:
        if Path(text).suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text}: use a {', '.join(suffixes)} file")
        return text

    return parse


def _link_url(text: str) -> str:
    """An argparse type: a MAVLink connection string (checked, not opened), in pymavlink's form."""
    from .mavlink.links import normalise_link

    try:
        return normalise_link(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _key(text: str) -> str:
    """An argparse type: a MAVLink 2 signing passphrase (not empty)."""
    if not text:
        raise argparse.ArgumentTypeError("the signing key is empty")
    return text


SIGNING_KEY_ENV = "UAV_PLANNER_SIGNING_KEY"
"""Environment variable a signing passphrase is read from when no option gives one (not in ``ps``)."""
_KEY_FILE_LIMIT = 4096
"""Most bytes read from a signing key file (a passphrase is one line)."""


def _key_file(text: str) -> str:
    """An argparse type: a file whose first line is the signing passphrase; returns the passphrase."""
    from .errors import MissionFileError
    from .io.checks import read_bytes, utf8_text

    try:  # a regular file only: a FIFO would block the open or the read forever
        data = read_bytes(Path(text), _KEY_FILE_LIMIT, "signing key file")
    except MissionFileError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    lines = utf8_text(data, "surrogateescape").splitlines()
    if not lines or not lines[0]:
        raise argparse.ArgumentTypeError(
            f"{file_name(text)}: the first line (the passphrase) is empty"
        )
    return lines[0]


def _passphrase(args: argparse.Namespace) -> str | None:
    """The signing passphrase: ``--signing-key``, ``--signing-key-file``, or the environment."""
    return args.signing_key or args.signing_key_file or os.environ.get(SIGNING_KEY_ENV) or None


def _add_signing_options(p: argparse.ArgumentParser, what: str) -> None:
    keys = p.add_mutually_exclusive_group()
    keys.add_argument(
        "--signing-key",
        type=_key,
        metavar="PASS",
        help=f"{what} with the key SHA-256(PASS), as MAVProxy's `signing setup PASS` "
        f"(visible in ps: prefer --signing-key-file or ${SIGNING_KEY_ENV}) (default: unsigned)",
    )
    keys.add_argument(
        "--signing-key-file",
        type=_key_file,
        metavar="FILE",
        help=f"as --signing-key, with the passphrase on FILE's first line (default: ${SIGNING_KEY_ENV})",
    )


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr, as the package's own errors are."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {file_name(message)}\n")


class _DefaultsFormatter(argparse.HelpFormatter):
    """Ends each option's help with its default; options without one explain it in words."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        default = action.default
        if (
            not action.option_strings
            or "%(default)" in text
            or "(default:" in text  # said in words
            or default is None
            or default is False
            or default is argparse.SUPPRESS
        ):
            return text
        return f"{text} (default: %(default)s)"


_Commands = argparse._SubParsersAction  # the type of ``add_subparsers()``


def _command(
    sub: _Commands, name: str, text: str, func: Callable[[argparse.Namespace], int]
) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        name, help=text, description=text, formatter_class=_DefaultsFormatter
    )
    p.set_defaults(func=func)
    return p


_WEIGHTS_HELP = (
    "heatmap model: an .onnx file from `uav-planner export-model`, or a weights file from "
    "`uav-planner train` (default: the shipped model)"
)


def _add_validate(sub: _Commands) -> None:
    text = "check mission files and summarise each"
    p = _command(sub, "validate", text, _cmd_validate)
    p.add_argument(
        "missions", nargs="+", metavar="MISSION", help=".plan, .geojson or local-map .json files"
    )
    p.add_argument(
        "--goal", type=latlon, help="LAT,LON, degrees, for every file (default: each file's goal)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _add_no_fly_option(p)
    _add_zone_options(p)


def _add_no_fly_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--no-fly",
        action="append",
        metavar="FILE",
        help="more no-fly zones (and a fence) from a .plan, GeoJSON, WPL fence or MAVProxy "
        "fence file; may be repeated (default: the mission file's own zones only)",
    )


def _instant(text: str) -> datetime:
    """An argparse type: an ISO-8601 date-time; without an offset it is UTC.

    Its year lies in :data:`~uav_planner.airspace.rules.FLIGHT_YEARS`, the last one excluded so
    that the longest ``--duration-min`` ends inside them.
    """
    from datetime import UTC, datetime

    from .airspace.rules import FLIGHT_YEARS

    try:
        t = datetime.fromisoformat(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected an ISO-8601 date-time such as 2026-12-19T10:00Z, got {text!r}"
        ) from None
    t = t if t.tzinfo is not None else t.replace(tzinfo=UTC)
    first, last = FLIGHT_YEARS
    try:
        year = t.astimezone(UTC).year
    except OverflowError:  # 0001-01-01T00:00+01:00 is in year 0 in UTC
        year = first - 1
    if not first <= year < last:
        raise argparse.ArgumentTypeError(
            f"expected a date-time in the years {first} to {last - 1}, got {text!r}"
        )
    return t


def _identifiers(text: str) -> list[str]:
    """An argparse type: comma-separated zone identifiers."""
    ids = [part.strip() for part in text.split(",") if part.strip()]
    if not ids:
        raise argparse.ArgumentTypeError(f"expected zone identifiers ID,ID,…, got {text!r}")
    return ids


MAX_DURATION_MIN = 7 * 24 * 60
"""Longest ``--duration-min`` (a week)."""
_DURATION = number(float, 0.0, high=MAX_DURATION_MIN, open_low=True)


def _add_zone_options(p: argparse.ArgumentParser) -> None:
    from .airspace.rules import CRUISE_SPEED_M_S, DEFAULT_VERTICAL_MARGIN_M

    g = p.add_argument_group("airspace (UAS geographical zones, ED-318 / ED-269)")
    g.add_argument(
        "--zones",
        action="append",
        metavar="FILE",
        help="zones to weigh (ED-318 GeoJSON or ED-269 JSON); repeat for more files; the ones "
        "that apply become no-fly zones (default: none)",
    )
    g.add_argument(
        "--at",
        type=_instant,
        metavar="ISO-8601",
        help="take-off time; without an offset, UTC (default: now)",
    )
    g.add_argument(
        "--duration-min",
        type=_DURATION,
        metavar="M",
        help=f"flight duration, minutes (default: estimated from the route at {CRUISE_SPEED_M_S:g} "
        "m/s, the climb and the descent)",
    )
    g.add_argument(
        "--vertical-margin",
        type=NON_NEGATIVE,
        default=DEFAULT_VERTICAL_MARGIN_M,
        metavar="M",
        help="the flight band is the altitude ± this, m",
    )
    g.add_argument(
        "--authorised",
        action="extend",
        type=_identifiers,
        metavar="ID,…",
        help="REQ_AUTHORIZATION zones the flight is authorised for; repeat for more "
        "(default: none)",
    )
    g.add_argument(
        "--accept-conditional",
        action="store_true",
        help="the flight meets the conditions of CONDITIONAL zones",
    )


def _add_plan(sub: _Commands) -> None:
    from .io.export import OUTPUT_SUFFIXES

    p = _command(sub, "plan", "route a mission around its no-fly zones and write it", _cmd_plan)
    p.add_argument(
        "mission", help="a .plan, .waypoints (QGC WPL 110), .geojson or local-map .json file"
    )
    _add_no_fly_option(p)
    PLANNING["--planner"].add_to(p)
    p.add_argument("--iterations", type=ITERATIONS, default=1000, help="RRT* iterations")
    p.add_argument(
        "--step", type=STEP, help="steering step, m, at least 0.1 (default: 10 grid cells)"
    )
    p.add_argument(
        "--rewire-radius",
        type=_radius,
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
    p.add_argument("--weights", help=_WEIGHTS_HELP)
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
    _add_fence_near_route(p)
    p.add_argument(
        "--out",
        type=_file(*OUTPUT_SUFFIXES),
        help="write the route: .plan, .waypoints or .geojson (default: write nothing)",
    )
    p.add_argument(
        "--record", type=_file(".rrd"), help="write a rerun recording (.rrd) (default: none)"
    )
    p.add_argument("--plot", type=_file(".png"), help="write a PNG figure (default: none)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _add_zone_options(p)
    _add_link_options(p, "--upload", own_output=False)


def _add_demo(sub: _Commands) -> None:
    text = "the main job end to end on the bundled default mission"
    p = _command(sub, "demo", text, _cmd_demo)
    p.add_argument("--mission", default=str(DEFAULT_MISSION), help="the mission to fly")
    PLANNING["--planner"].add_to(p)
    p.add_argument("--seed", type=SEED, default=0, help="random seed")
    p.add_argument("--out", default="demo-out", help="output folder")
    p.add_argument(
        "--time-scale",
        type=POSITIVE,
        default=40.0,
        help="simulated seconds per wall-clock second",
    )
    p.add_argument(
        "--flight-timeout", type=POSITIVE, default=60.0, help="longest simulated flight, s"
    )
    p.add_argument("--no-fly", action="store_true", help="stop after the upload")


def _add_bench(sub: _Commands) -> None:
    text = "the paper's benchmark over every planner and map"
    p = _command(sub, "bench", text, _cmd_bench)
    # The bench modules are imported only when bench runs, not for every command's parser.
    p.add_argument(
        "--maps", help="folder of local-map JSON files (default: the 15 bundled benchmark maps)"
    )
    p.add_argument("--runs", type=COUNT, default=10, help="runs per planner per map")
    p.add_argument("--planners", help="comma-separated planner names (default: all)")
    p.add_argument("--iterations", type=ITERATIONS, default=1000, help="iterations per run")
    p.add_argument(
        "--time-budget",
        type=POSITIVE,
        help="also run every planner on this wall-clock budget per run, s (default: no such runs)",
    )
    p.add_argument(
        "--ompl",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="add OMPL's RRTstar, InformedRRTstar, BITstar (default: when the bench extra is installed)",
    )
    p.add_argument("--out", default="bench-out", help="output folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--record-dir",
        help="write a rerun recording of run 0 per planner per map here (default: none)",
    )
    p.add_argument("--weights", help=_WEIGHTS_HELP)


def _add_link_options(
    p: argparse.ArgumentParser, url_flag: str = "--connection", *, own_output: bool = True
) -> None:
    required = url_flag == "--connection"
    p.add_argument(
        url_flag,
        dest="connection",
        required=required,
        type=_link_url,
        metavar="URL",
        help="connection string: pymavlink's udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, "
        "tcpin:HOST:PORT, /dev/ttyACM0,57600, or MAVSDK's udp://:14540, tcp://HOST:PORT, "
        "serial:///dev/ttyACM0:57600" + ("" if required else " (default: no upload)"),
    )
    _add_signing_options(p, "sign MAVLink 2 messages and require signed answers")
    p.add_argument(
        "--timeout",
        type=POSITIVE,
        metavar="S",
        help="overall bound, seconds: the heartbeat wait and every transfer end within it "
        "(default: 10 s for the heartbeat, then each transfer by its own deadline)",
    )
    p.add_argument(
        "--step-timeout",
        type=POSITIVE,
        default=1.5,
        metavar="S",
        help="seconds each protocol step waits before retrying",
    )
    p.add_argument("--retries", type=NATURAL, default=5, help="retries per protocol step")
    p.add_argument(
        "--target-system",
        type=SYSTEM_ID,
        metavar="ID",
        help="the vehicle's MAVLink system id (default: the only vehicle heard; several is an error)",
    )
    p.add_argument(
        "--target-component",
        type=SYSTEM_ID,
        metavar="ID",
        help="the vehicle's component id (default: its autopilot, else its lowest)",
    )
    p.add_argument(
        "--source-system",
        type=SYSTEM_ID,
        default=255,
        metavar="ID",
        help="our own MAVLink system id, 1-255 (255 is QGroundControl's too)",
    )
    p.add_argument(
        "--source-component",
        type=COMPONENT_ID,
        default=190,
        metavar="ID",
        help="our own MAVLink component id, 0-255 (190: MAV_COMP_ID_MISSIONPLANNER)",
    )
    p.add_argument(
        "--progress",
        action="store_true",
        help="show a progress bar even when stderr is not a terminal",
    )
    if own_output:
        p.add_argument("--json", action="store_true", help="print one JSON object")


def _add_upload(sub: _Commands) -> None:
    text = "upload a mission (and geofence) to a vehicle and verify it"
    p = _command(sub, "upload", text, _cmd_upload)
    p.add_argument("file", help="a .plan or .waypoints (QGC WPL 110) file")
    which = p.add_mutually_exclusive_group()
    which.add_argument(
        "--fence", action="store_true", help="also upload the .plan's geofence and rally points"
    )
    which.add_argument(
        "--only",
        type=_upload_parts,
        metavar="PARTS",
        help="upload only these parts of a .plan, in this order: any of mission,fence,rally "
        "(comma-separated); a mission not sent is not checked against the fence "
        "(default: mission; with --fence all three)",
    )
    p.add_argument(
        "--no-verify", action="store_true", help="do not read the items back to compare them"
    )
    _add_fence_near_route(p)
    _add_link_options(p)


_UPLOAD_PARTS = ("mission", "fence", "rally")
"""What ``upload --only`` can name, in the order they are sent."""


def _upload_parts(text: str) -> tuple[str, ...]:
    """``--only``'s parts, each once, in the order of :data:`_UPLOAD_PARTS`."""
    names = {n.strip() for n in text.split(",")}
    unknown = sorted(names - set(_UPLOAD_PARTS))
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"expected any of {','.join(_UPLOAD_PARTS)} separated by commas, got {text!r}"
        )
    return tuple(n for n in _UPLOAD_PARTS if n in names)


def _add_fence_near_route(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--fence-near-route",
        type=NON_NEGATIVE,
        metavar="M",
        help="send only the no-fly zones within M metres of the route, merged and simplified "
        "outward (M tightened if need be) to fit the vehicle's fence storage (default: the "
        "whole fence)",
    )


def _add_download(sub: _Commands) -> None:
    text = "read a vehicle's mission, geofence or rally points"
    p = _command(sub, "download", text, _cmd_download)
    p.add_argument(
        "--out",
        required=True,
        metavar="FILE",
        help="FILE.plan: mission, fence and rally points as one QGroundControl plan; "
        "FILE.waypoints: one of them as QGC WPL 110",
    )
    p.add_argument(
        "--type",
        choices=("mission", "fence", "rally"),
        help="what a .waypoints file gets (default: mission)",
    )
    _add_link_options(p)


def _add_clear(sub: _Commands) -> None:
    text = "clear a vehicle's mission, geofence or rally points (MISSION_CLEAR_ALL)"
    p = _command(sub, "clear", text, _cmd_clear)
    p.add_argument(
        "--type",
        choices=("mission", "fence", "rally", "all"),
        default="mission",
        help="what to clear",
    )
    _add_link_options(p)


SIM_LISTEN = "udpin:127.0.0.1:14560"
"""Where ``uav-planner sim`` listens by default: not 14550, which a running QGroundControl holds
(it is where PX4 and ArduPilot SITL send to the ground station), nor MAVSDK's 14540."""


def _add_sim(sub: _Commands) -> None:
    text = "run a simulated MAVLink autopilot to test ground stations against"
    p = _command(sub, "sim", text, _cmd_sim)
    p.add_argument(
        "--listen",
        default=SIM_LISTEN,
        type=_link_url,
        metavar="URL",
        help="where the vehicle listens (tcpin:HOST:PORT for TCP)",
    )
    p.add_argument(
        "--flavour",
        choices=[f.value for f in Flavour],
        default=DEFAULT_FLAVOUR.value,
        help="the autopilot it behaves as (its personality)",
    )
    p.add_argument(
        "--loss", type=LOSS, default=0.0, metavar="F", help="fraction of packets lost each way"
    )
    p.add_argument(
        "--duplicate",
        type=FRACTION,
        default=0.0,
        metavar="F",
        help="fraction of packets delivered twice",
    )
    p.add_argument(
        "--delay",
        type=NON_NEGATIVE,
        default=0.0,
        metavar="S",
        help="latency added to every packet, seconds",
    )
    p.add_argument("--seed", type=SEED, default=0, help="seed of the fault injection")
    _add_signing_options(p, "require MAVLink 2 signing")
    p.add_argument("--speed", type=POSITIVE, default=10.0, metavar="M/S", help="flight speed")
    p.add_argument(
        "--time-scale",
        type=POSITIVE,
        default=1.0,
        metavar="X",
        help="simulated seconds per wall-clock second",
    )
    p.add_argument(
        "--duration",
        type=POSITIVE,
        metavar="S",
        help="stop after this many seconds (default: run until interrupted)",
    )


# --- learning: dataset, train and export-model (train and export-model need the train extra) ---


def _cmd_dataset(args: argparse.Namespace) -> int:
    from .learning.dataset import generate

    _check_folder("--out", args.out, "manifest.json")
    manifest = generate(
        Path(args.out),
        args.maps,
        args.pairs_per_map,
        seed=args.seed,
        workers=args.workers,
        clearance_px=args.clearance_px,
        progress=not args.quiet,
    )
    print(
        f"{manifest['samples']} samples from {manifest['maps']} maps in {file_name(args.out)} "
        f"({manifest['seconds']:.1f} s, {manifest['samples_per_s']:.1f} samples/s "
        f"with {manifest['workers']} worker(s))"
    )
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from .heatmap.registry import require_torch

    require_torch("training")
    from .learning.train import TrainConfig, train

    _check_outputs({"--data": args.data}, {"--out": args.out})
    config = TrainConfig(
        encoder=args.encoder,
        epochs=args.epochs,
        lr=args.lr,
        batch_size=args.batch_size,
        val_fraction=args.val_fraction,
        seed=args.seed,
        device=args.device,
        threads=args.threads,
        max_minutes=args.max_minutes,
        bce_weight=args.bce_weight,
        precision=args.precision,
    )
    result = train(
        Path(args.data), Path(args.out), config, resume=args.resume, progress=not args.quiet
    )
    print(
        f"best validation Dice {result.best_val_dice:.3f} (IoU {result.best_val_iou:.3f}) "
        f"at epoch {result.best_epoch}; {result.epochs_run} epochs in "
        f"{result.seconds / 60:.1f} min; weights {file_name(args.out)}, "
        f"log {file_name(result.log_path)}"
    )
    return 0


def _cmd_export_model(args: argparse.Namespace) -> int:
    from .errors import OutputError
    from .heatmap.registry import require_torch

    require_torch("exporting a weights file")
    from .learning.export import export_onnx
    from .learning.weights import load_model

    _check_outputs({"the weights file": args.weights}, {"--out": args.out})
    out = Path(args.out)
    if out.suffix.lower() != ".onnx":
        raise OutputError(out, "an ONNX model file must end in .onnx (give --out NAME.onnx)")
    worst = export_onnx(load_model(Path(args.weights)), out)
    print(
        f"wrote {file_name(out)}: ONNX Runtime agrees with torch to {worst:.1e} on the bundled "
        f"missions; plan with --weights {file_name(out)}"
    )
    return 0


def _add_dataset(sub: _Commands) -> None:
    text = "generate A*-labelled training maps for the U-Net"
    p = _command(sub, "dataset", text, _cmd_dataset)
    p.add_argument("--maps", type=COUNT, required=True, help="number of random maps")
    p.add_argument("--pairs-per-map", type=COUNT, default=3, help="start-goal pairs per map")
    p.add_argument("--out", required=True, help="output folder (shards + manifest.json)")
    p.add_argument("--workers", type=WORKERS, default=1, help="worker processes")
    p.add_argument("--seed", type=SEED, default=0, help="first map seed (training range)")
    p.add_argument("--clearance-px", type=NON_NEGATIVE, default=0.0, help="A* clearance, cells")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _add_export_model(sub: _Commands) -> None:
    text = "turn a weights file into the ONNX model the planners start fastest with"
    p = _command(sub, "export-model", text, _cmd_export_model)
    p.add_argument("weights", help="weights file from `uav-planner train` (.pt)")
    p.add_argument("--out", required=True, help="ONNX model to write (.onnx)")


def _add_train(sub: _Commands) -> None:
    p = _command(sub, "train", "train the heatmap U-Net on a dataset folder", _cmd_train)
    p.add_argument("--data", required=True, help="dataset folder from `uav-planner dataset`")
    p.add_argument("--out", required=True, help="weights file to write (.pt)")
    p.add_argument(
        "--encoder", choices=("compact", "resnet50"), default="compact", help="U-Net encoder"
    )
    p.add_argument("--epochs", type=COUNT, default=10, help="training epochs")
    p.add_argument("--lr", type=POSITIVE, default=2e-3, help="Adam learning rate")
    p.add_argument("--batch-size", type=COUNT, default=16, help="samples per batch")
    p.add_argument(
        "--val-fraction", type=OPEN_FRACTION, default=0.1, help="share of maps for validation"
    )
    p.add_argument("--seed", type=SEED, default=0, help="random seed")
    p.add_argument("--device", choices=("cpu", "cuda"), default="cpu", help="torch device")
    p.add_argument("--threads", type=WORKERS, default=2, help="torch CPU threads")
    p.add_argument(
        "--max-minutes",
        type=POSITIVE,
        help="stop after this wall time, minutes (default: run every epoch)",
    )
    p.add_argument(
        "--bce-weight", type=NON_NEGATIVE, default=0.0, help="add this × BCE to the Dice loss"
    )
    p.add_argument(
        "--precision",
        choices=("fp32", "bf16"),
        default="fp32",
        help="bf16: forward pass under bfloat16 autocast (about 2x faster on AMX CPUs)",
    )
    p.add_argument("--resume", action="store_true", help="continue from OUT's checkpoint")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command; a bad option is one line on stderr, exit 2."""
    parser = _Parser(
        prog="uav-planner",
        description="Plan safe UAV routes around no-fly zones and send them to an autopilot.",
        formatter_class=_DefaultsFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in (
        _add_validate,
        _add_plan,
        _add_demo,
        _add_bench,
        _add_upload,
        _add_download,
        _add_clear,
        _add_sim,
        _add_dataset,
        _add_train,
        _add_export_model,
    ):
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return its exit code.

    0: done. 1: a runtime failure (no path found, a MAVLink transfer refused or timed out, a
    simulated flight that left free space). 2: bad input (an option out of range, a mission,
    weights or dataset file that cannot be used, a file that cannot be read or written).
    130: interrupted. Every failure is one line on stderr, never a traceback.
    """
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # --help, --version, or a bad option (already reported)
        return int(e.code or 0)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING)
    try:
        return int(args.func(args))
    except UavPlannerError as e:  # escaped again: a message may quote what a file holds
        print(f"uav-planner {args.command}: error: {file_name(str(e))}", file=sys.stderr)
        return e.exit_code
    except OSError as e:
        print(f"uav-planner {args.command}: error: {file_name(str(e))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"uav-planner {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
