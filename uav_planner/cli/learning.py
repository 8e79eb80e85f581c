"""``dataset``, ``train`` and ``export-model`` (the last two need the train extra)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..io.checks import file_name
from ..io.outputs import check_folder, check_outputs
from ..options import COUNT, NON_NEGATIVE, OPEN_FRACTION, POSITIVE, SEED, WORKERS
from .common import Commands, command


def _cmd_dataset(args: argparse.Namespace) -> int:
    from ..learning.dataset import generate

    check_folder("--out", args.out, "manifest.json")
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
    from ..heatmap.registry import require_torch

    require_torch("training")
    from ..learning.train import TrainConfig, train

    check_outputs({"--data": args.data}, {"--out": args.out})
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
    from ..errors import OutputError
    from ..heatmap.registry import require_torch

    require_torch("exporting a weights file")
    from ..learning.export import export_onnx
    from ..learning.weights import load_model

    check_outputs({"the weights file": args.weights}, {"--out": args.out})
    out = Path(args.out)
    if out.suffix.lower() != ".onnx":
        raise OutputError(out, "an ONNX model file must end in .onnx (give --out NAME.onnx)")
    worst = export_onnx(out, load_model(Path(args.weights)))
    print(
        f"wrote {file_name(out)}: ONNX Runtime agrees with torch to {worst:.1e} on the bundled "
        f"missions; plan with --weights {file_name(out)}"
    )
    return 0


def add_dataset(sub: Commands) -> None:
    """Add ``dataset``."""
    text = "generate A*-labelled training maps for the U-Net"
    p = command(sub, "dataset", text, _cmd_dataset)
    p.add_argument("--maps", type=COUNT, required=True, help="number of random maps")
    p.add_argument("--pairs-per-map", type=COUNT, default=3, help="start-goal pairs per map")
    p.add_argument("--out", required=True, help="output folder (shards + manifest.json)")
    p.add_argument("--workers", type=WORKERS, default=1, help="worker processes")
    p.add_argument("--seed", type=SEED, default=0, help="first map seed (training range)")
    p.add_argument("--clearance-px", type=NON_NEGATIVE, default=0.0, help="A* clearance, cells")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def add_export_model(sub: Commands) -> None:
    """Add ``export-model``."""
    text = "turn a weights file into the ONNX model the planners start fastest with"
    p = command(sub, "export-model", text, _cmd_export_model)
    p.add_argument("weights", help="weights file from `uav-planner train` (.pt)")
    p.add_argument("--out", required=True, help="ONNX model to write (.onnx)")


def add_train(sub: Commands) -> None:
    """Add ``train``."""
    p = command(sub, "train", "train the heatmap U-Net on a dataset folder", _cmd_train)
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
