"""Shipped heatmap-model weights: the registry, the file format and checked loading.

A weights file is ``torch.save`` of a dict ``{"format": 1, "encoder": str, "state_dict": {...},
"meta": {...}}``; it is read with ``torch.load(weights_only=True)`` (no pickled code runs) after
its sha256 is checked against :class:`Weights`. The shipped files live in the repository's
``models/`` folder, installed as the package ``uav_planner._models`` and found by
:func:`uav_planner.shipped.shipped_path`, after a regular ``pip install`` as well as an editable
one. Nothing is ever downloaded.
"""

from __future__ import annotations

import hashlib
import io
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

import torch

from ..errors import ModelError
from ..io.atomic import write_bytes
from ..shipped import shipped_path
from .unet import ENCODERS, UNet

FORMAT = 1
"""Version of the weights-file layout."""

MAKE_HINT = (
    "make one with `uav-planner dataset --maps 6000 --pairs-per-map 3 --out data/train && "
    "uav-planner train --data data/train --out {path}`"
)
"""How to make a weights file, for error messages."""

SHIPPED_HINT = (
    "restore the shipped file from the repository's models/, or "
    + MAKE_HINT
    + " and load it with HeatmapModel.load(path=...)"
)
"""What to do when a shipped weights file is missing or damaged, for error messages."""


@dataclass(frozen=True)
class WeightsInfo:
    """A shipped checkpoint.

    Attributes
    ----------
    file
        File name inside ``models/``.
    sha256
        Hex digest of the file.
    encoder
        U-Net encoder it fits (``"compact"`` or ``"resnet50"``).
    val_dice, val_iou
        Validation Dice and IoU (p > 0.5) recorded when it was trained (models/README.md).
    """

    file: str
    sha256: str
    encoder: str
    val_dice: float
    val_iou: float


class Weights(Enum):
    """Known weights, in the style of torchvision's weight enums.

    ``DEFAULT`` is the one the neural planners load.
    """

    COMPACT_V2 = WeightsInfo(
        file="unet_compact_v2.pt",
        sha256="227f0f657d94a01c47e6d184fed8a05ada4a3a21167799e569cbc1be5d51f72d",
        encoder="compact",
        val_dice=0.719,
        val_iou=0.591,
    )
    DEFAULT = COMPACT_V2

    @classmethod
    def resolve(cls, weights: Weights | str) -> Weights:
        """A member from itself or its name (``"DEFAULT"``, ``"COMPACT_V2"``).

        Raises
        ------
        ModelError
            Unknown name.
        """
        if isinstance(weights, Weights):
            return weights
        try:
            return cls[weights]
        except KeyError:
            names = ", ".join(cls.__members__)
            raise ModelError(f"unknown weights {weights!r} (known: {names})") from None

    @property
    def path(self) -> Path:
        """Where the file is (it may be missing)."""
        return shipped_path("models", self.value.file)


def sha256_of(path: Path) -> str:
    """Hex sha256 of a file."""
    h = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def save_weights(path: Path, model: UNet, meta: dict[str, Any]) -> None:
    """Write ``model``'s weights (float32, CPU) and ``meta`` to ``path`` atomically."""
    state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
    buf = io.BytesIO()
    torch.save(
        {"format": FORMAT, "encoder": model.encoder_name, "state_dict": state, "meta": meta}, buf
    )
    write_bytes(path, buf.getvalue())


def read_weights(path: Path, sha256: str | None = None) -> dict[str, Any]:
    """Read a weights file: ``{"encoder", "state_dict", "meta", ...}``.

    Parameters
    ----------
    path
        The file.
    sha256
        Expected hex digest; ``None`` skips the check (a file you trained yourself).

    Raises
    ------
    ModelError
        Missing, checksum mismatch, unreadable or not a weights file; the message names the file
        and the command that makes one.
    """
    hint = (MAKE_HINT if sha256 is None else SHIPPED_HINT).format(path=path)
    if not path.is_file():
        raise ModelError(f"{path}: no such weights file ({hint})")
    if sha256 is not None and sha256_of(path) != sha256:
        raise ModelError(
            f"{path}: sha256 mismatch, the file is corrupt or not the shipped one ({hint})"
        )
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises many types (pickle, zip, runtime) for a damaged file
        raise ModelError(f"{path}: unreadable weights file ({type(e).__name__}; {hint})") from None
    if not (
        isinstance(data, dict)
        and data.get("format") == FORMAT
        and isinstance(data.get("state_dict"), dict)
        and isinstance(data.get("encoder"), str)
    ):
        raise ModelError(f"{path}: not a uav-planner weights file ({hint})")
    return data


def load_model(path: Path, sha256: str | None = None) -> UNet:
    """A U-Net with the weights of any weights file (its encoder read from the file), in eval mode.

    Raises
    ------
    ModelError
        As :func:`read_weights`, or the weights do not fit the network.
    """
    data = read_weights(path, sha256)
    if data["encoder"] not in ENCODERS:
        raise ModelError(f"{path}: unknown encoder {data['encoder']!r}")
    model = UNet(data["encoder"])
    try:
        model.load_state_dict(data["state_dict"])
    except RuntimeError as e:
        first = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ModelError(
            f"{path}: weights do not fit the {data['encoder']} U-Net ({first})"
        ) from None
    return model.eval()


def _build(encoder: str, weights: Weights | str | None) -> UNet:
    if weights is None:
        return UNet(encoder)
    w = Weights.resolve(weights)
    if w.value.encoder != encoder:
        raise ModelError(f"{w.name} holds a {w.value.encoder} U-Net, not a {encoder} one")
    return load_model(w.path, w.value.sha256)


def unet_compact(*, weights: Weights | str | None = None) -> UNet:
    """The compact U-Net (the default model).

    Parameters
    ----------
    weights
        A :class:`~.weights.Weights` member or its name (``"DEFAULT"``) to load from ``models/``;
        ``None`` for random initial weights. Loaded weights come in eval mode.

    Raises
    ------
    ModelError
        The weights file is missing, corrupt or does not fit the network.
    """
    return _build("compact", weights)


def unet_resnet50(*, weights: Weights | str | None = None) -> UNet:
    """The paper's U-Net with a ResNet-50 encoder (about 33 M parameters).

    Parameters
    ----------
    weights
        As for :func:`unet_compact`; no ResNet-50 checkpoint is shipped, so a trained one must be
        registered in :class:`~.weights.Weights` first.
    """
    return _build("resnet50", weights)
