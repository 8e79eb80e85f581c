"""The ``uav-planner`` command line: a thin layer over the Python API.

Every sub-command is a ``_cmd_<name>(args) -> int`` function registered in :func:`build_parser`.
Errors of this package print one line on stderr and exit non-zero (2 for bad input); they never
show a traceback.
"""

from __future__ import annotations

import argparse
import importlib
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
from .mission import LatLon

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
        # Imported by name: io/qgc_plan.py (read_plan_items) is written on another branch, and
        # this keeps the type check passing before and after it lands.
        try:
            qgc_plan = importlib.import_module("uav_planner.io.qgc_plan")
        except ModuleNotFoundError:
            raise MissionFileError(
                path, "", "this installation cannot read .plan files", "use a .waypoints file"
            ) from None
        mission_items, fence, rally = qgc_plan.read_plan_items(path)
        sets = [(0, list(mission_items))]
        if args.fence:
            sets += [(1, list(fence)), (2, list(rally))]
        return sets
    if suffix in (".waypoints", ".txt"):
        items = read_wpl(path)
        return [(items[0].mission_type if items else 0, items)]
    raise MissionFileError(path, "", "expected a .plan or .waypoints (QGC WPL 110) file")


def _cmd_upload(args: argparse.Namespace) -> int:
    import time

    from .mavlink.safety import check_route
    from .mavlink.wire import MISSION_TYPE_NAMES

    sets = _upload_sets(args)
    by_type = dict(sets)
    # Every leg that leaves for the vehicle is checked against the geofence that goes with it.
    check_route(by_type.get(0, []), by_type.get(1, []))
    started = time.monotonic()
    report: dict[str, Any] = {"connection": args.connection, "uploads": []}
    with _connect(args) as vehicle:
        report["system"], report["flavour"] = vehicle.target[0], vehicle.flavour.value
        for mission_type, items in sets:
            name = MISSION_TYPE_NAMES[mission_type]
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
    mission_type = {"mission": 0, "fence": 1, "rally": 2}[args.type]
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
    from .mavlink.items import Flavour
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


def _add_link_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--connection",
        required=True,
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

    _add_mavlink_commands(sub)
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
