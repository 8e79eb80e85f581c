"""The ``uav-planner`` command line: a thin layer over the Python API.

Every sub-command is a ``_cmd_<name>(args) -> int`` function registered in :func:`build_parser`.
Errors of this package print one line on stderr and exit non-zero (2 for bad input); they never
show a traceback.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Sequence

import numpy as np
from shapely.geometry import LineString

from . import __version__
from .errors import UavPlannerError
from .geometry.workspace import Workspace
from .io import load_mission
from .mission import LatLon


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


def _cmd_bench(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .bench import BenchConfig, run_bench, tables, write_outputs

    if args.runs < 1 or args.iterations < 1:
        raise UavPlannerError("--runs and --iterations must be ≥ 1")
    config = BenchConfig(
        maps_dir=Path(args.maps),
        out_dir=Path(args.out),
        planners=args.planners.split(",") if args.planners else None,
        runs=args.runs,
        iterations=args.iterations,
        time_budget_s=args.time_budget,
        ompl=args.ompl,
        progress=not args.no_progress,
    )
    result = run_bench(config)
    write_outputs(result, config.out_dir)
    print(tables(result.rows).split("## Per category")[1].split("\n", 1)[1].strip())
    print(f"wrote {config.out_dir}/runs.csv, tables.md and {len(result.maps)} map figures")
    return 0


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

    from .bench import DEFAULT_MAPS

    p = sub.add_parser("bench", help="the paper's benchmark over every planner and map")
    p.add_argument("--maps", default=str(DEFAULT_MAPS), help="folder of local-map JSON files")
    p.add_argument("--runs", type=int, default=10, help="runs per planner per map (default 10)")
    p.add_argument("--planners", help="comma-separated planner names (default: all)")
    p.add_argument("--iterations", type=int, default=1000, help="iterations per run (default 1000)")
    p.add_argument("--time-budget", type=float, help="wall-clock budget per run, seconds")
    p.add_argument(
        "--ompl",
        action="store_true",
        help="add OMPL's RRTstar, InformedRRTstar, BITstar (bench extra)",
    )
    p.add_argument("--out", default="bench-out", help="output folder (default bench-out)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_bench)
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
