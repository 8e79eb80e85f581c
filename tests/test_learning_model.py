"""The U-Net builders, the Dice loss and a short training run."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
import torch

from uav_planner.learning.dataset import generate
from uav_planner.learning.train import TrainConfig, dice_loss, hard_scores, train
from uav_planner.learning.unet import UNet
from uav_planner.learning.weights import unet_compact, unet_resnet50


@pytest.mark.parametrize(("build", "batch"), [(unet_compact, 2), (unet_resnet50, 1)])
def test_encoders_build_and_run(build: Callable[..., UNet], batch: int) -> None:
    torch.manual_seed(0)
    net = build(weights=None).eval()
    with torch.inference_mode():
        out = net(torch.rand(batch, 3, 224, 224))
    assert out.shape == (batch, 1, 224, 224)
    assert torch.isfinite(out).all()


def test_resnet50_has_the_bottleneck_stages() -> None:
    net = unet_resnet50()
    enc = net.encoder
    assert [len(s) for s in enc.stages] == [3, 4, 6, 3]  # type: ignore[union-attr]
    assert 30e6 < sum(p.numel() for p in net.parameters()) < 40e6


def test_dice_loss_and_scores() -> None:
    y = torch.zeros(2, 1, 8, 8)
    y[:, :, 2:5, 2:5] = 1
    perfect = (y * 2 - 1) * 20
    assert float(dice_loss(perfect, y)) < 1e-3
    assert float(dice_loss(-perfect, y)) > 0.9
    dice, iou = hard_scores(perfect, y)
    assert torch.allclose(dice, torch.ones(2)) and torch.allclose(iou, torch.ones(2))


def test_two_epochs_lower_the_loss_and_resume(tmp_path: Path) -> None:
    data = tmp_path / "ds"
    manifest = generate(data, 12, 3)
    assert manifest["samples"] >= 32
    out = tmp_path / "m.pt"
    config = TrainConfig(epochs=2, lr=5e-3, batch_size=8, val_fraction=0.2, seed=0)
    first = train(data, out, TrainConfig(**{**config.__dict__, "epochs": 1}))
    resumed = train(data, out, config, resume=True)
    assert resumed.epochs_run == 2
    assert resumed.history[1]["train_loss"] < resumed.history[0]["train_loss"]
    assert resumed.history[0] == first.history[0]
    assert out.is_file() and out.with_suffix(".csv").read_text().count("\n") == 3
    assert resumed.train_samples + resumed.val_samples == manifest["samples"]
    half = train(
        data, tmp_path / "bf16.pt", TrainConfig(**{**config.__dict__, "precision": "bf16"})
    )
    assert half.history[1]["train_loss"] < half.history[0]["train_loss"]
