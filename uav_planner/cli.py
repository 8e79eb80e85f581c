"""The ``uav-planner`` command line: a thin layer over the Python API.

Every sub-command is a ``_cmd_<name>(args) -> int`` function registered in :func:`build_parser`.
Errors of this package print one line on stderr and exit non-zero (2 for bad input); they never
show a traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from shapely.geometry import LineString

from . import __version__
from .errors import UavPlannerError
from .geometry.workspace import Workspace
from .io import load_mission
from .mission import FinalAction, Flavour, LatLon
from .vocabulary import MissionType, mission_type_name

if TYPE_CHECKING:
    from .mavlink.client import Vehicle


def _latlon(text: str) -> LatLon:
    try:
        lat, lon = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LAT,LON in degrees, got {text!r}") from None
    return lat, lon


def _cmd_validate(args: argparse.Namespace) -> int:
    mission = load_mission(args.mission, goal=args.goal)
    ws = Workspace.from_mission(mission)
    fence_area = ws.fence.area
    direct = LineString([ws.start, ws.goal])
    summary = {
        "mission": mission.name,
        "fence_area_m2": round(fence_area, 1),
        "no_fly_zones": len(ws.no_fly),
        "free_fraction": round(ws.free.area / fence_area, 4),
        "clearance_m": ws.clearance_m,
        "altitude_m": mission.altitude_m,
        "straight_line_m": round(float(np.hypot(*(ws.goal - ws.start))), 2),
        "start_sees_goal": bool(ws.free.covers(direct)),
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(
            f"{summary['mission']}: fence {fence_area / 1e6:.3f} km², "
            f"{summary['no_fly_zones']} no-fly zones, free {100 * summary['free_fraction']:.1f} %, "
            f"clearance {ws.clearance_m:g} m, start→goal {summary['straight_line_m']:.1f} m "
            f"({'in sight' if summary['start_sees_goal'] else 'blocked'})"
        )
    return 0


def _radius(text: str) -> float | str:
    if text == "auto":
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected metres or 'auto', got {text!r}") from None


def _cmd_plan(args: argparse.Namespace) -> int:
    from .errors import PlanningError
    from .io.export import OUTPUT_SUFFIXES, write_mission
    from .planning.planners import Planner, PlannerOptions
    from .planning.smoothing import SmoothingOptions

    if args.out and Path(args.out).suffix.lower() not in OUTPUT_SUFFIXES:
        raise UavPlannerError(f"--out {args.out}: use a {', '.join(OUTPUT_SUFFIXES)} file")
    mission = load_mission(
        args.mission, goal=args.goal, clearance_m=args.clearance, altitude_m=args.altitude
    )
    try:
        options = PlannerOptions(
            iterations=args.iterations,
            step_m=args.step,
            rewire_radius_m=args.rewire_radius,
            time_budget_s=args.time_budget,
            stop_at_first=args.first_solution,
            alpha=args.alpha,
            smoothing=SmoothingOptions(
                turn_radius_m=args.turn_radius, waypoint_spacing_m=args.waypoint_spacing
            ),
        )
    except ValueError as e:
        raise UavPlannerError(f"invalid option: {e}") from None
    weights = Path(args.weights) if args.weights else None
    planner = Planner(args.planner, options, seed=args.seed, weights=weights)
    recorder = None
    if args.record:
        from .viz.record import RerunRecorder

        recorder = RerunRecorder(args.record, planner.name)
    result = planner.plan(mission, observer=recorder)
    if recorder is not None:
        recorder.finish(result)
    if args.plot:
        from .viz.plot import plot_plan

        plot_plan(result, args.plot)
    summary: dict[str, Any] = {
        "planner": result.planner,
        "success": result.success,
        "path_length_m": round(result.smoothed.length_m, 3) if result.success else None,
        "raw_path_length_m": round(result.raw.length_m, 3) if result.success else None,
        "smoothness_rad": round(result.smoothed.smoothness_rad, 4) if result.success else None,
        "planning_time_s": round(result.planning_time_s, 6),
        "iterations": result.search.iterations,
        "waypoints": [
            [round(float(a), 8), round(float(b), 8), round(float(c), 3)]
            for a, b, c in result.waypoints()
        ]
        if result.success
        else [],
    }
    if not result.success:
        if args.json:
            print(json.dumps(summary))
        raise PlanningError(
            f"{result.planner} found no path in {result.search.iterations} iterations; "
            "try more --iterations, a --time-budget, or a smaller --clearance"
        )
    final = FinalAction(args.final_action)
    flavour = Flavour(args.flavour)
    written = []
    uploaded = ""
    if args.out:
        written.append(
            write_mission(
                result, args.out, fence=not args.no_fence, final_action=final, flavour=flavour
            )
        )
    if args.connection:
        from .mavlink.upload import upload_plan

        with _connect(args) as vehicle, _progress_bar(args, "upload") as bar:
            sent = upload_plan(
                vehicle,
                result,
                fence=not args.no_fence,
                final_action=final,
                progress=_transfer_callback(bar),
            )
        summary["upload"] = dataclasses.asdict(sent)
        uploaded = (
            f"; uploaded to {args.connection} ("
            + ", ".join(f"{n} {k}" for k, n in sent.counts.items())
            + f" items, {sent.flavour}, verified)"
        )
    if args.json:
        print(json.dumps(summary))
    else:
        print(
            f"{result.planner}: {summary['path_length_m']:.1f} m (raw {summary['raw_path_length_m']:.1f} m), "
            f"{len(summary['waypoints'])} waypoints, turning {summary['smoothness_rad']:.2f} rad, "
            f"planned in {1000 * result.planning_time_s:.1f} ms"
            + "".join(f"; wrote {p}" for p in written)
            + (f"; recorded {args.record}" if args.record else "")
            + (f"; plotted {args.plot}" if args.plot else "")
            + uploaded
        )
    return 0


WEIGHTS_HELP = "heatmap weights file from `uav-planner train` (default: the shipped model)"

DEFAULT_MISSION = Path(__file__).resolve().parents[1] / "missions" / "default.plan"
"""The bundled default mission (in a source checkout)."""


def _cmd_demo(args: argparse.Namespace) -> int:
    import time

    from .errors import PlanningError
    from .io.export import write_mission
    from .mavlink.client import connect
    from .mavlink.upload import upload_plan
    from .planning.planners import Planner
    from .sim.vehicle import SimConfig, SimVehicle
    from .viz.plot import plot_plan
    from .viz.record import RerunRecorder

    out = Path(args.out)
    mission = load_mission(args.mission)
    planner = Planner(args.planner, seed=args.seed)
    recorder = RerunRecorder(out / "route.rrd", planner.name)
    result = planner.plan(mission, observer=recorder)
    recorder.finish(result)
    if not result.success:
        raise PlanningError(f"{planner.name} found no path for {args.mission}")
    write_mission(result, out / "route.plan")
    plot_plan(result, out / "route.png")
    print(
        f"planned {mission.name!r} with {planner.name}: {result.smoothed.length_m:.1f} m "
        f"(raw {result.raw.length_m:.1f} m, straight line "
        f"{float(np.hypot(*(result.workspace.goal - result.workspace.start))):.1f} m) in "
        f"{1000 * result.planning_time_s:.1f} ms, {len(result.smoothed_path)} waypoints"
    )
    print(
        f"wrote {out / 'route.plan'}, {out / 'route.rrd'} (open: rerun {out / 'route.rrd'}), {out / 'route.png'}"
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
            sent = upload_plan(vehicle, result)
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
    ws = result.workspace
    track = ws.frame.to_local(flight.positions[:, :2])
    bad = ws.path_violations(track)
    flown = float(np.hypot(*np.diff(track, axis=0).T).sum())
    print(
        f"simulated flight: {len(track)} streamed positions over {flown:.0f} m, items reached "
        f"{list(flight.reached)}; "
        + (
            "every leg inside the fence and clear of every no-fly zone"
            if not bad
            else f"{len(bad)} legs OUTSIDE free space"
        )
    )
    if bad:
        raise PlanningError(f"the simulated flight left the free space on {len(bad)} legs")
    return 0


def _ompl_installed() -> bool:
    import importlib.util

    return importlib.util.find_spec("ompl") is not None


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench.runner import BenchConfig, run_bench, tables, write_outputs

    if args.runs < 1 or args.iterations < 1:
        raise UavPlannerError("--runs and --iterations must be ≥ 1")
    if args.time_budget is not None and not args.time_budget > 0:
        raise UavPlannerError(f"--time-budget must be > 0 s, got {args.time_budget:g}")
    config = BenchConfig(
        maps_dir=Path(args.maps),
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
    print(tables(result.rows).split("## Per category")[1].split("\n", 1)[1].strip())
    print(f"wrote {config.out_dir}/runs.csv, tables.md and {len(result.maps)} map figures")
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
    from .mavlink.client import connect

    return connect(
        args.connection,
        timeout=args.timeout,
        signing_key=args.signing_key,
        step_timeout_s=args.step_timeout,
        retries=args.retries,
    )


def _upload_sets(args: argparse.Namespace) -> list[tuple[int, list[Any]]]:
    from .errors import MissionFileError
    from .io.wpl import read_wpl

    path = Path(args.file)
    suffix = path.suffix.lower()
    if suffix == ".plan":
        from .io.qgc_plan import read_plan_items

        mission_items, fence, rally = read_plan_items(path)
        sets: list[tuple[int, list[Any]]] = [(MissionType.MISSION, list(mission_items))]
        if args.fence:
            sets += [(MissionType.FENCE, list(fence)), (MissionType.RALLY, list(rally))]
        return sets
    if suffix in (".waypoints", ".txt"):
        items = read_wpl(path)
        return [(items[0].mission_type if items else MissionType.MISSION, items)]
    raise MissionFileError(path, "", "expected a .plan or .waypoints (QGC WPL 110) file")


def _cmd_upload(args: argparse.Namespace) -> int:
    import time

    from .mavlink.safety import check_route

    sets = _upload_sets(args)
    by_type = dict(sets)
    # Every leg that leaves for the vehicle is checked against the geofence that goes with it.
    check_route(by_type.get(MissionType.MISSION, []), by_type.get(MissionType.FENCE, []))
    started = time.monotonic()
    report: dict[str, Any] = {"connection": args.connection, "uploads": []}
    with _connect(args) as vehicle:
        report["system"], report["flavour"] = vehicle.target[0], vehicle.flavour.value
        for mission_type, items in sets:
            name = mission_type_name(mission_type)
            with _progress_bar(args, f"upload {name}") as bar:
                vehicle.upload(
                    items,
                    mission_type,
                    verify=not args.no_verify,
                    progress=_transfer_callback(bar),
                )
            report["uploads"].append(
                {"type": name, "items": len(items), "verified": not args.no_verify}
            )
    report["seconds"] = round(time.monotonic() - started, 3)
    if args.json:
        print(json.dumps(report))
    else:
        done = ", ".join(f"{u['items']} {u['type']} items" for u in report["uploads"])
        check = "" if args.no_verify else ", verified"
        print(f"uploaded {done} to system {report['system']} ({report['flavour']}){check}")
    return 0


def _cmd_download(args: argparse.Namespace) -> int:
    from .errors import MissionFileError
    from .io.wpl import write_wpl

    out = Path(args.out)
    if out.suffix.lower() not in (".waypoints", ".txt"):
        raise MissionFileError(out, "", "downloads are written as .waypoints (QGC WPL 110) files")
    mission_type = MissionType[args.type.upper()]
    with (
        _connect(args) as vehicle,
        _progress_bar(args, f"download {args.type}") as bar,
    ):
        items = vehicle.download(mission_type, progress=_transfer_callback(bar))
        system = vehicle.target[0]
    write_wpl(out, items)
    if args.json:
        print(
            json.dumps(
                {
                    "connection": args.connection,
                    "system": system,
                    "type": args.type,
                    "items": len(items),
                    "out": str(out),
                }
            )
        )
    else:
        print(f"downloaded {len(items)} {args.type} items from system {system} to {out}")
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
        signing_key=signing_key(args.signing_key) if args.signing_key else None,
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


def _number(
    kind: type[float] | type[int],
    low: float,
    *,
    high: float = math.inf,
    open_low: bool = False,
    open_high: bool = False,
) -> Callable[[str], float]:
    """An argparse type: a number of ``kind`` in the range from ``low`` to ``high``."""

    def parse(text: str) -> float:
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not (low < v if open_low else low <= v) or not (v < high if open_high else v <= high):
            left, right = "(" if open_low else "[", ")" if open_high else "]"
            raise argparse.ArgumentTypeError(f"{text} is outside {left}{low:g}, {high:g}{right}")
        return v

    return parse


_POSITIVE = _number(float, 0.0, open_low=True, open_high=True)
_NON_NEGATIVE = _number(float, 0.0, open_high=True)
_LOSS = _number(float, 0.0, high=1.0, open_high=True)
_FRACTION = _number(float, 0.0, high=1.0)


def _add_link_options(
    p: argparse.ArgumentParser, url_flag: str = "--connection", *, own_output: bool = True
) -> None:
    p.add_argument(
        url_flag,
        dest="connection",
        required=url_flag == "--connection",
        metavar="URL",
        help="pymavlink connection string, e.g. udpout:127.0.0.1:14550, tcp:HOST:PORT, /dev/ttyACM0,57600",
    )
    p.add_argument(
        "--signing-key",
        metavar="KEY",
        help="MAVLink 2 signing key: 64 hex digits or a passphrase (SHA-256, as MAVProxy)",
    )
    p.add_argument(
        "--timeout",
        type=_POSITIVE,
        default=10.0,
        metavar="S",
        help="seconds to wait for the vehicle's heartbeat (default 10)",
    )
    p.add_argument(
        "--step-timeout",
        type=_POSITIVE,
        default=1.5,
        metavar="S",
        help="seconds each protocol step waits before retrying (default 1.5)",
    )
    p.add_argument(
        "--retries", type=_number(int, 0), default=5, help="retries per protocol step (default 5)"
    )
    p.add_argument(
        "--progress",
        action="store_true",
        help="show a progress bar even when stderr is not a terminal",
    )
    if own_output:
        p.add_argument("--json", action="store_true", help="print one JSON object")


def _add_mavlink_commands(sub: Any) -> None:
    p = sub.add_parser("upload", help="upload a mission (and geofence) to a vehicle and verify it")
    p.add_argument("file", help="a .plan or .waypoints (QGC WPL 110) file")
    p.add_argument(
        "--fence", action="store_true", help="also upload the .plan's geofence and rally points"
    )
    p.add_argument(
        "--no-verify", action="store_true", help="do not read the items back to compare them"
    )
    _add_link_options(p)
    p.set_defaults(func=_cmd_upload)

    p = sub.add_parser("download", help="read a vehicle's mission, geofence or rally points")
    p.add_argument("--out", required=True, metavar="FILE", help="the .waypoints file to write")
    p.add_argument(
        "--type",
        choices=("mission", "fence", "rally"),
        default="mission",
        help="what to read (default mission)",
    )
    _add_link_options(p)
    p.set_defaults(func=_cmd_download)

    p = sub.add_parser(
        "sim", help="run a simulated MAVLink autopilot to test ground stations against"
    )
    p.add_argument(
        "--listen",
        default="udpin:127.0.0.1:14550",
        metavar="URL",
        help="where the vehicle listens (default udpin:127.0.0.1:14550; tcpin:HOST:PORT for TCP)",
    )
    p.add_argument(
        "--flavour",
        choices=("ardupilot", "px4"),
        default="ardupilot",
        help="autopilot conventions (default ardupilot)",
    )
    p.add_argument(
        "--loss",
        type=_LOSS,
        default=0.0,
        metavar="F",
        help="fraction of packets lost each way (default 0)",
    )
    p.add_argument(
        "--duplicate",
        type=_FRACTION,
        default=0.0,
        metavar="F",
        help="fraction of packets delivered twice (default 0)",
    )
    p.add_argument(
        "--delay",
        type=_NON_NEGATIVE,
        default=0.0,
        metavar="S",
        help="latency added to every packet, seconds (default 0)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the fault injection (default 0)")
    p.add_argument(
        "--signing-key",
        metavar="KEY",
        help="require MAVLink 2 signing with this key (64 hex digits or a passphrase)",
    )
    p.add_argument(
        "--speed", type=_POSITIVE, default=10.0, metavar="M/S", help="flight speed (default 10)"
    )
    p.add_argument(
        "--time-scale",
        type=_POSITIVE,
        default=1.0,
        metavar="X",
        help="simulated seconds per wall-clock second (default 1)",
    )
    p.add_argument(
        "--duration",
        type=_POSITIVE,
        metavar="S",
        help="stop after this many seconds (default: run until interrupted)",
    )
    p.set_defaults(func=_cmd_sim)


# -- end of MAVLink commands -----------------------------------------------------------------
# --- learning: dataset and train (torch is imported only inside these commands) ---


def _cmd_dataset(args: argparse.Namespace) -> int:
    from .learning.dataset import generate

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
        f"{manifest['samples']} samples from {manifest['maps']} maps in {args.out} "
        f"({manifest['seconds']:.1f} s, {manifest['samples_per_s']:.1f} samples/s "
        f"with {manifest['workers']} worker(s))"
    )
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from .learning.train import TrainConfig, train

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
        f"{result.seconds / 60:.1f} min; weights {args.out}, log {result.log_path}"
    )
    return 0


def _add_learning_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("dataset", help="generate A*-labelled training maps for the U-Net")
    p.add_argument("--maps", type=int, required=True, help="number of random maps")
    p.add_argument("--pairs-per-map", type=int, default=3, help="start-goal pairs per map")
    p.add_argument("--out", required=True, help="output folder (shards + manifest.json)")
    p.add_argument("--workers", type=int, default=1, help="worker processes")
    p.add_argument("--seed", type=int, default=0, help="first map seed (training range)")
    p.add_argument("--clearance-px", type=float, default=0.0, help="A* clearance, cells")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_dataset)

    p = sub.add_parser("train", help="train the heatmap U-Net on a dataset folder")
    p.add_argument("--data", required=True, help="dataset folder from `uav-planner dataset`")
    p.add_argument("--out", required=True, help="weights file to write (.pt)")
    p.add_argument("--encoder", choices=["compact", "resnet50"], default="compact")
    p.add_argument("--epochs", type=int, default=10)
    p.add_argument("--lr", type=float, default=2e-3, help="Adam learning rate")
    p.add_argument("--batch-size", type=int, default=16)
    p.add_argument("--val-fraction", type=float, default=0.1, help="share of maps for validation")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", choices=["cpu", "cuda"], default="cpu")
    p.add_argument("--threads", type=int, default=2, help="torch CPU threads")
    p.add_argument("--max-minutes", type=float, default=None, help="stop after this wall time")
    p.add_argument("--bce-weight", type=float, default=0.0, help="add this × BCE to the Dice loss")
    p.add_argument(
        "--precision",
        default="fp32",
        help="fp32, or bf16: forward pass under bfloat16 autocast (about 2x faster on AMX CPUs)",
    )
    p.add_argument("--resume", action="store_true", help="continue from OUT's checkpoint")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_train)


# --- end learning ---


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command."""
    parser = argparse.ArgumentParser(
        prog="uav-planner",
        description="Plan safe UAV routes around no-fly zones and send them to an autopilot.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("validate", help="check a mission file and summarise it")
    p.add_argument("mission", help="a .plan, .geojson or local-map .json file")
    p.add_argument("--goal", type=_latlon, help="LAT,LON overriding the file's goal")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_validate)

    from .planning.planners import RECIPES

    p = sub.add_parser("plan", help="plan a route for a mission and write it")
    p.add_argument("mission", help="a .plan, .geojson or local-map .json file")
    p.add_argument(
        "--planner",
        default="neural-informed-rrt-star",
        choices=list(RECIPES),
        help="default: %(default)s",
    )
    p.add_argument("--iterations", type=int, default=1000, help="RRT* iterations (default 1000)")
    p.add_argument("--step", type=float, help="steering step, m (default: 10 grid cells)")
    p.add_argument(
        "--rewire-radius", type=_radius, help="rewiring radius, m or 'auto' (default: the step)"
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--time-budget", type=float, help="wall-clock budget, s (inference included)")
    p.add_argument("--first-solution", action="store_true", help="stop at the first path found")
    p.add_argument(
        "--alpha", type=float, default=0.5, help="weight of the learned heatmap (default 0.5)"
    )
    p.add_argument("--weights", help=WEIGHTS_HELP)
    p.add_argument("--goal", type=_latlon, help="LAT,LON overriding the file's goal")
    p.add_argument(
        "--clearance", type=float, help="clearance from zones and fence, m (overrides the file)"
    )
    p.add_argument("--altitude", type=float, help="altitude above home, m (overrides the file)")
    p.add_argument(
        "--turn-radius", type=float, default=5.0, help="corner radius of the smoothed path, m"
    )
    p.add_argument("--waypoint-spacing", type=float, help="longest leg between waypoints, m")
    p.add_argument("--final-action", choices=[a.value for a in FinalAction], default="land")
    p.add_argument(
        "--flavour", choices=[f.value for f in Flavour], default="px4", help="autopilot conventions"
    )
    p.add_argument("--no-fence", action="store_true", help="leave the geofence out of a .plan")
    p.add_argument("--out", help="write the route: .plan, .waypoints or .geojson")
    p.add_argument("--record", help="write a rerun recording (.rrd)")
    p.add_argument("--plot", help="write a PNG figure")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _add_link_options(p, "--upload", own_output=False)
    p.set_defaults(func=_cmd_plan)

    p = sub.add_parser("demo", help="the main job end to end on the bundled default mission")
    p.add_argument(
        "--mission", default=str(DEFAULT_MISSION), help="default: the bundled default.plan"
    )
    p.add_argument("--planner", default="neural-informed-rrt-star", choices=list(RECIPES))
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--out", default="demo-out", help="output folder (default demo-out)")
    p.add_argument(
        "--time-scale", type=float, default=40.0, help="simulated flight speed-up (default 40)"
    )
    p.add_argument("--flight-timeout", type=float, default=60.0, help="longest simulated flight, s")
    p.add_argument("--no-fly", action="store_true", help="stop after the upload")
    p.set_defaults(func=_cmd_demo)

    from .bench.runner import DEFAULT_MAPS

    p = sub.add_parser("bench", help="the paper's benchmark over every planner and map")
    p.add_argument("--maps", default=str(DEFAULT_MAPS), help="folder of local-map JSON files")
    p.add_argument("--runs", type=int, default=10, help="runs per planner per map (default 10)")
    p.add_argument("--planners", help="comma-separated planner names (default: all)")
    p.add_argument("--iterations", type=int, default=1000, help="iterations per run (default 1000)")
    p.add_argument(
        "--time-budget",
        type=float,
        help="also run every planner on this wall-clock budget per run, s",
    )
    p.add_argument(
        "--ompl",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="add OMPL's RRTstar, InformedRRTstar, BITstar (default: when the bench extra is installed)",
    )
    p.add_argument("--out", default="bench-out", help="output folder (default bench-out)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--record-dir", help="write a rerun recording of run 0 per planner per map here")
    p.add_argument("--weights", help=WEIGHTS_HELP)
    p.set_defaults(func=_cmd_bench)
    _add_mavlink_commands(sub)
    _add_learning_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING)
    try:
        return int(args.func(args))
    except UavPlannerError as e:
        print(f"uav-planner {args.command}: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print(f"uav-planner {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
