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
from pathlib import Path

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
