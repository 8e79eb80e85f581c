"""Supervised training of the heatmap U-Net on an A* dataset: Adam, Dice loss, best by validation Dice.

The validation split is by map seed (a map and its start–goal repositionings and obstacle
variations fall on one side), so validation maps are unseen. Each training batch gets one random
flip and 90° rotation (:func:`.dataset.augment`). The learning rate follows a cosine from ``lr``
down to ``lr / 20`` over the run's progress, set per step: the share of the epochs done or, with
``max_minutes``, the share of the wall time spent, whichever is further along — so a run cut short
by its time budget still ends at a low learning rate.

Files: ``OUT`` holds the best model so far (:func:`.weights.save_weights`), ``OUT.ckpt`` the last
epoch's full state for ``resume=True``, ``OUT.csv`` one row per epoch.
"""

from __future__ import annotations

import csv
import io
import logging
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from numpy.typing import NDArray
from torch import Tensor

from ..errors import ModelError
from ..io.atomic import write_bytes, write_text
from . import dataset
from .unet import ENCODERS, UNet
from .weights import save_weights

log = logging.getLogger(__name__)

LOG_FIELDS = (
    "epoch",
    "train_loss",
    "train_dice",
    "val_loss",
    "val_dice",
    "val_iou",
    "lr",
    "train_samples",
    "seconds",
)
"""Columns of the CSV log (``seconds``: wall time since the run began, resumed runs included)."""

PRECISIONS = ("fp32", "bf16")


@dataclass(frozen=True)
class TrainConfig:
    """Training settings.

    Attributes
    ----------
    encoder
        ``"compact"`` or ``"resnet50"``.
    epochs
        Passes over the training split.
    lr
        Adam's initial learning rate.
    batch_size
        Samples per step.
    val_fraction
        Share of the maps held out for validation.
    seed
        Seeds the split, the initial weights, the shuffling and the augmentation.
    device
        ``"cpu"`` or ``"cuda"``.
    threads
        torch intra-op threads on the CPU.
    max_minutes
        Stop (after validating) once this wall time is spent; ``None`` for no limit.
    bce_weight
        Weight of a binary cross-entropy term added to the Dice loss (0 = Dice only, the paper's).
    precision
        ``"fp32"``, or ``"bf16"``: the forward pass under bfloat16 autocast (weights, optimiser,
        loss and validation stay float32) — about twice the training speed on a CPU with AMX or
        AVX-512 BF16, and on recent GPUs.
    """

    encoder: str = "compact"
    epochs: int = 10
    lr: float = 2e-3
    batch_size: int = 16
    val_fraction: float = 0.1
    seed: int = 0
    device: str = "cpu"
    threads: int = 2
    max_minutes: float | None = None
    bce_weight: float = 0.0
    precision: str = "fp32"

    def __post_init__(self) -> None:
        checks = [
            (self.encoder in ENCODERS, f"encoder must be one of {ENCODERS}"),
            (self.epochs >= 1, "--epochs must be at least 1"),
            (self.lr > 0, "--lr must be positive"),
            (self.batch_size >= 1, "--batch-size must be at least 1"),
            (0 < self.val_fraction < 1, "--val-fraction must be in (0, 1)"),
            (self.device in ("cpu", "cuda"), "--device must be cpu or cuda"),
            (self.threads >= 1, "--threads must be at least 1"),
            (self.max_minutes is None or self.max_minutes > 0, "--max-minutes must be positive"),
            (self.bce_weight >= 0, "--bce-weight must not be negative"),
            (self.precision in PRECISIONS, f"--precision must be one of {PRECISIONS}"),
        ]
        for ok, text in checks:
            if not ok:
                raise dataset.DatasetError(text)


@dataclass(frozen=True)
class TrainResult:
    """What a run achieved.

    Attributes
    ----------
    best_epoch
        Epoch (1-based) of the best validation Dice.
    best_val_dice, best_val_iou
        Mean per-sample Dice and IoU of the thresholded (p > 0.5) heatmap on validation.
    epochs_run
        Epochs completed, resumed ones included.
    seconds
        Wall time, resumed runs included.
    train_samples, val_samples
        Split sizes.
    log_path
        The CSV log.
    history
        The log's rows.
    """

    best_epoch: int
    best_val_dice: float
    best_val_iou: float
    epochs_run: int
    seconds: float
    train_samples: int
    val_samples: int
    log_path: Path
    history: list[dict[str, float]]


def dice_loss(logits: Tensor, target: Tensor, eps: float = 1.0) -> Tensor:
    """Soft Dice loss ``1 − 2|P∩Y| / (|P| + |Y|)`` per sample, averaged over the batch.

    ``logits`` and ``target`` are ``(B, 1, H, W)``; ``P = sigmoid(logits)``; ``eps`` smooths empty
    masks.
    """
    p = torch.sigmoid(logits).flatten(1)
    y = target.flatten(1)
    inter = (p * y).sum(1)
    return (1 - (2 * inter + eps) / (p.sum(1) + y.sum(1) + eps)).mean()


def hard_scores(logits: Tensor, target: Tensor) -> tuple[Tensor, Tensor]:
    """Per-sample Dice and IoU of ``logits > 0`` (p > 0.5) against ``target``; ``(B,)`` each."""
    p = (logits > 0).flatten(1).float()
    y = target.flatten(1)
    inter = (p * y).sum(1)
    union = p.sum(1) + y.sum(1)
    dice = torch.where(union > 0, 2 * inter / union.clamp(min=1), torch.ones_like(inter))
    iou = torch.where(union > 0, inter / (union - inter).clamp(min=1), torch.ones_like(inter))
    return dice, iou


def split_by_map(
    seeds: NDArray[np.int64], val_fraction: float, seed: int
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Sample indices ``(train, val)``: a random ``val_fraction`` of the map seeds is held out."""
    maps = np.unique(seeds)
    rng = np.random.default_rng([seed, 1])
    n_val = max(1, round(val_fraction * len(maps))) if len(maps) > 1 else 0
    val_maps = rng.permutation(maps)[:n_val]
    is_val = np.isin(seeds, val_maps)
    return np.flatnonzero(~is_val), np.flatnonzero(is_val)


def batch_tensors(
    codes: NDArray[np.uint8], labels: NDArray[np.uint8], device: torch.device
) -> tuple[Tensor, Tensor]:
    """``(B, 3, H, W)`` images and ``(B, 1, H, W)`` labels as float tensors on ``device``."""
    x = torch.from_numpy(dataset.decode(codes)).to(device)
    y = torch.from_numpy(labels[:, None].astype(np.float32)).to(device)
    return x, y


def evaluate(
    model: UNet,
    codes: NDArray[np.uint8],
    labels: NDArray[np.uint8],
    *,
    batch_size: int = 32,
    device: torch.device | None = None,
) -> dict[str, float]:
    """Mean Dice loss and hard Dice / IoU (p > 0.5) of ``model`` over the given samples."""
    device = device or torch.device("cpu")
    model.eval()
    loss_sum, dice, iou = 0.0, [], []
    with torch.inference_mode():
        for i in range(0, len(codes), batch_size):
            x, y = batch_tensors(codes[i : i + batch_size], labels[i : i + batch_size], device)
            logits = model(x)
            loss_sum += float(dice_loss(logits, y)) * len(x)
            d, j = hard_scores(logits, y)
            dice.append(d.cpu())
            iou.append(j.cpu())
    n = max(1, len(codes))
    return {
        "loss": loss_sum / n,
        "dice": float(torch.cat(dice).mean()) if dice else 0.0,
        "iou": float(torch.cat(iou).mean()) if iou else 0.0,
    }


def _lr_at(config: TrainConfig, progress: float) -> float:
    """Cosine from ``lr`` (progress 0) to ``lr / 20`` (progress 1)."""
    t = min(1.0, max(0.0, progress))
    lo = config.lr / 20
    return lo + 0.5 * (config.lr - lo) * (1 + math.cos(math.pi * t))


def _ckpt_path(out: Path) -> Path:
    return out.with_name(out.name + ".ckpt")


def train(
    data_dir: Path,
    out: Path,
    config: TrainConfig,
    *,
    resume: bool = False,
    progress: bool = False,
) -> TrainResult:
    """Train a U-Net on ``data_dir`` and write the best weights to ``out``.

    Parameters
    ----------
    data_dir
        A dataset folder (:func:`.dataset.generate`).
    out
        The best-model file; ``out.ckpt`` and ``out.csv`` are written beside it.
    config
        The settings.
    resume
        Continue from ``out.ckpt`` (same data and settings) instead of starting over.
    progress
        Show a tqdm bar per epoch with the running loss and Dice.

    Raises
    ------
    DatasetError
        The dataset cannot be read or the settings are invalid.
    ModelError
        ``resume`` without a readable checkpoint, or CUDA asked for but absent.
    """
    if config.device == "cuda" and not torch.cuda.is_available():
        raise ModelError("--device cuda: no CUDA device is available (use --device cpu)")
    device = torch.device(config.device)
    torch.set_num_threads(config.threads)
    codes, labels, seeds, _ = dataset.load(data_dir)
    tr, va = split_by_map(seeds, config.val_fraction, config.seed)
    if len(tr) == 0 or len(va) == 0:
        raise dataset.DatasetError(f"{data_dir}: too few maps for a training and validation split")
    torch.manual_seed(config.seed)
    model = UNet(config.encoder).to(device)
    opt = torch.optim.Adam(model.parameters(), lr=config.lr)
    log_path = out.with_name(out.stem + ".csv")
    history: list[dict[str, float]] = []
    start_epoch, elapsed0 = 0, 0.0
    best = {"epoch": 0, "dice": -1.0, "iou": 0.0}
    if resume:
        start_epoch, elapsed0, best, history = _resume(_ckpt_path(out), config, model, opt)
    t0 = time.perf_counter() - elapsed0
    deadline = None if config.max_minutes is None else t0 + 60 * config.max_minutes
    lr = config.lr
    for epoch in range(start_epoch, config.epochs):
        rng = np.random.default_rng([config.seed, 2, epoch])
        order = tr[rng.permutation(len(tr))]
        loss_sum, dice_sum, seen, lr = _train_epoch(
            model,
            opt,
            config,
            (codes, labels),
            order,
            rng,
            epoch,
            device,
            (t0, deadline),
            lr,
            progress,
        )
        val = evaluate(model, codes[va], labels[va], batch_size=32, device=device)
        row = {
            "epoch": epoch + 1,
            "train_loss": loss_sum / max(1, seen),
            "train_dice": dice_sum / max(1, seen),
            "val_loss": val["loss"],
            "val_dice": val["dice"],
            "val_iou": val["iou"],
            "lr": lr,
            "train_samples": seen,
            "seconds": time.perf_counter() - t0,
        }
        history.append(row)
        log.info("epoch %d: %s", epoch + 1, row)
        if val["dice"] > best["dice"]:
            best = {"epoch": epoch + 1, "dice": val["dice"], "iou": val["iou"]}
            save_weights(
                out,
                model,
                meta={
                    "epoch": epoch + 1,
                    "val_dice": val["dice"],
                    "val_iou": val["iou"],
                    "train_samples": len(tr),
                    "val_samples": len(va),
                    "config": asdict(config),
                },
            )
        _write_log(log_path, history)
        _write_checkpoint(_ckpt_path(out), model, opt, config, epoch + 1, t0, best, history)
        if deadline is not None and time.perf_counter() > deadline:
            log.info("stopping after epoch %d: --max-minutes reached", epoch + 1)
            break
    return TrainResult(
        best_epoch=int(best["epoch"]),
        best_val_dice=float(best["dice"]),
        best_val_iou=float(best["iou"]),
        epochs_run=len(history),
        seconds=time.perf_counter() - t0,
        train_samples=len(tr),
        val_samples=len(va),
        log_path=log_path,
        history=history,
    )


def _resume(
    path: Path, config: TrainConfig, model: UNet, opt: torch.optim.Optimizer
) -> tuple[int, float, dict[str, Any], list[dict[str, float]]]:
    """Load the checkpoint at ``path`` into ``model`` and ``opt``.

    Returns the epochs done, the seconds spent, the best epoch's scores and the history.

    Raises
    ------
    ModelError
        The checkpoint is unreadable or was made with other settings than ``config`` (its
        ``epochs`` and ``max_minutes`` may differ).
    """
    state = _read_checkpoint(path)
    free = {"epochs", "max_minutes"}  # a resumed run may be extended or given more time
    saved = {**asdict(TrainConfig()), **state["config"]}  # fields added since: defaults
    if {k: v for k, v in saved.items() if k not in free} != {
        k: v for k, v in asdict(config).items() if k not in free
    }:
        raise ModelError(f"{path}: was made with other settings than these")
    model.load_state_dict(state["model"])
    opt.load_state_dict(state["optimizer"])
    return int(state["epoch"]), float(state["seconds"]), dict(state["best"]), list(state["history"])


def _train_epoch(
    model: UNet,
    opt: torch.optim.Optimizer,
    config: TrainConfig,
    data: tuple[NDArray[np.uint8], NDArray[np.uint8]],
    order: NDArray[np.int64],
    rng: np.random.Generator,
    epoch: int,
    device: torch.device,
    clock: tuple[float, float | None],
    lr: float,
    progress: bool,
) -> tuple[float, float, int, float]:
    """Train one epoch on the samples ``order`` (in that order, augmented with ``rng``).

    ``data`` is the dataset's ``(codes, labels)``; ``clock`` is ``(t0, deadline)`` in
    ``time.perf_counter`` seconds (no deadline: ``None``), and the epoch stops after the batch that
    passes the deadline. The learning rate follows :func:`_lr_at` over the whole run (or the time
    to the deadline, if that is further along).

    Returns
    -------
    tuple
        The sum of the batch losses × batch sizes, the sum of the hard Dice scores, the samples
        seen, and the last learning rate (``lr`` if no batch ran).
    """
    from tqdm import tqdm

    codes, labels = data
    t0, deadline = clock
    model.train()
    steps = range(0, len(order), config.batch_size)
    bar = tqdm(steps, desc=f"epoch {epoch + 1}/{config.epochs}", disable=not progress)
    loss_sum, dice_sum, seen = 0.0, 0.0, 0
    for i in bar:
        done = (epoch + i / len(order)) / config.epochs
        if deadline is not None:
            done = max(done, (time.perf_counter() - t0) / (deadline - t0))
        lr = _lr_at(config, done)
        for group in opt.param_groups:
            group["lr"] = lr
        idx = np.sort(order[i : i + config.batch_size])
        c, y_np = dataset.augment(rng, codes[idx], labels[idx])
        x, y = batch_tensors(c, y_np, device)
        with torch.autocast(device.type, torch.bfloat16, enabled=config.precision == "bf16"):
            logits = model(x).float()
        loss = dice_loss(logits, y)
        if config.bce_weight > 0:
            loss = loss + config.bce_weight * F.binary_cross_entropy_with_logits(logits, y)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        with torch.no_grad():
            d, _ = hard_scores(logits, y)
        loss_sum += float(loss.detach()) * len(idx)
        dice_sum += float(d.sum())
        seen += len(idx)
        bar.set_postfix(loss=f"{loss_sum / seen:.3f}", dice=f"{dice_sum / seen:.3f}")
        if deadline is not None and time.perf_counter() > deadline:
            break
    bar.close()
    return loss_sum, dice_sum, seen, lr


def _write_log(path: Path, history: list[dict[str, float]]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=LOG_FIELDS, lineterminator="\n")
    w.writeheader()
    for row in history:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    write_text(path, buf.getvalue())


def _write_checkpoint(
    path: Path,
    model: UNet,
    opt: torch.optim.Optimizer,
    config: TrainConfig,
    epoch: int,
    t0: float,
    best: dict[str, Any],
    history: list[dict[str, float]],
) -> None:
    buf = io.BytesIO()
    torch.save(
        {
            "model": model.state_dict(),
            "optimizer": opt.state_dict(),
            "config": asdict(config),
            "epoch": epoch,
            "seconds": time.perf_counter() - t0,
            "best": best,
            "history": history,
        },
        buf,
    )
    write_bytes(path, buf.getvalue())


def _read_checkpoint(path: Path) -> dict[str, Any]:
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise ModelError(f"{path}: no checkpoint to resume from (run without --resume)") from None
    except Exception as e:  # torch raises many types for a damaged file
        raise ModelError(f"{path}: unreadable checkpoint ({type(e).__name__})") from None
    if not isinstance(state, dict) or "model" not in state:
        raise ModelError(f"{path}: not a training checkpoint")
    return state
