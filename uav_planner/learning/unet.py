"""The heatmap U-Net: ``(B, 3, 224, 224)`` map images in, ``(B, 1, 224, 224)`` path logits out.

An encoder gives feature maps at strides 2, 4, 8, …; the decoder climbs back, upsampling each level
to the next one's size and concatenating that level's features (the skip connections), then a
1×1 head and a bilinear upsampling to the input size.

Two encoders:

``compact`` (the default)
    Strided 3×3 conv–BN–ReLU pairs, widths :data:`COMPACT_WIDTHS` at strides 2 … 64, sized so one
    map runs in a few milliseconds on two CPU cores; its deepest level sees the whole map, which
    the path between two far-apart marks needs.
``resnet50``
    The paper's encoder: the ResNet-50 stem and its four bottleneck stages (3, 4, 6, 3 blocks,
    widths 256 … 2048), written here and trained from scratch since no pretrained download exists
    on these machines. He et al., "Deep Residual Learning for Image Recognition", CVPR 2016.

The builders that take a keyword-only ``weights=`` (torchvision style) live in :mod:`.weights`,
which imports this module; this module never imports the weights registry.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

COMPACT_WIDTHS = (12, 24, 48, 96, 128, 160)
"""Channels of the compact encoder's levels, strides 2, 4, …, 64."""

RESNET50_BLOCKS = (3, 4, 6, 3)
"""Bottleneck blocks per ResNet-50 stage."""

ENCODERS = ("compact", "resnet50")
"""Known encoder names."""


def _conv_bn_relu(c_in: int, c_out: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
    )


class CompactEncoder(nn.Module):
    """Each level: a stride-2 conv–BN–ReLU then a stride-1 one; widths :data:`COMPACT_WIDTHS`."""

    def __init__(self, widths: tuple[int, ...] = COMPACT_WIDTHS) -> None:
        super().__init__()
        ins = (3, *widths[:-1])
        self.levels = nn.ModuleList(
            nn.Sequential(_conv_bn_relu(i, o, 2), _conv_bn_relu(o, o))
            for i, o in zip(ins, widths, strict=True)
        )
        self.channels = tuple(widths)

    def forward(self, x: Tensor) -> list[Tensor]:
        """Feature maps of every level, finest (stride 2) first."""
        out = []
        for level in self.levels:
            x = level(x)
            out.append(x)
        return out


class Bottleneck(nn.Module):
    """ResNet bottleneck: 1×1 reduce, 3×3 (with the stride), 1×1 expand ×4, plus the shortcut."""

    expansion = 4

    def __init__(self, c_in: int, width: int, stride: int = 1) -> None:
        super().__init__()
        c_out = width * self.expansion
        self.body = nn.Sequential(
            nn.Conv2d(c_in, width, 1, bias=False),
            nn.BatchNorm2d(width),
            nn.ReLU(inplace=True),
            nn.Conv2d(width, width, 3, stride, 1, bias=False),
            nn.BatchNorm2d(width),
            nn.ReLU(inplace=True),
            nn.Conv2d(width, c_out, 1, bias=False),
            nn.BatchNorm2d(c_out),
        )
        self.shortcut: nn.Module = nn.Identity()
        if stride != 1 or c_in != c_out:
            self.shortcut = nn.Sequential(
                nn.Conv2d(c_in, c_out, 1, stride, bias=False), nn.BatchNorm2d(c_out)
            )

    def forward(self, x: Tensor) -> Tensor:
        """``(B, c_in, H, W)`` → ``(B, 4·width, H/stride, W/stride)``: ReLU of body + shortcut."""
        return F.relu(self.body(x) + self.shortcut(x))


class ResNet50Encoder(nn.Module):
    """ResNet-50 stem (7×7 stride-2 conv, 3×3 max-pool) and four bottleneck stages."""

    def __init__(self) -> None:
        super().__init__()
        self.stem = nn.Sequential(
            nn.Conv2d(3, 64, 7, 2, 3, bias=False), nn.BatchNorm2d(64), nn.ReLU(inplace=True)
        )
        self.pool = nn.MaxPool2d(3, 2, 1)
        stages = []
        c_in = 64
        for i, (blocks, width) in enumerate(zip(RESNET50_BLOCKS, (64, 128, 256, 512), strict=True)):
            layers = []
            for b in range(blocks):
                layers.append(Bottleneck(c_in, width, stride=2 if (b == 0 and i > 0) else 1))
                c_in = width * Bottleneck.expansion
            stages.append(nn.Sequential(*layers))
        self.stages = nn.ModuleList(stages)
        self.channels = (64, 256, 512, 1024, 2048)

    def forward(self, x: Tensor) -> list[Tensor]:
        """Feature maps at strides 2 (stem), 4, 8, 16 and 32."""
        x = self.stem(x)
        out = [x]
        x = self.pool(x)
        for stage in self.stages:
            x = stage(x)
            out.append(x)
        return out


class UNet(nn.Module):
    """Encoder + skip-connected decoder + 1×1 head; logits at the input's size.

    Parameters
    ----------
    encoder
        ``"compact"`` or ``"resnet50"``.
    """

    def __init__(self, encoder: str = "compact") -> None:
        super().__init__()
        if encoder not in ENCODERS:
            raise ValueError(f"encoder must be one of {ENCODERS}, not {encoder!r}")
        self.encoder_name = encoder
        self.encoder: CompactEncoder | ResNet50Encoder = (
            CompactEncoder() if encoder == "compact" else ResNet50Encoder()
        )
        ch = self.encoder.channels
        # Decoder width per level (the deepest level has no decoder block): the compact one keeps
        # each level's width, the resnet50 one narrows the wide bottleneck features.
        dec = ch[:-1] if encoder == "compact" else (32, 64, 128, 256)
        below = [ch[-1], *dec[:0:-1]]
        self.decoder = nn.ModuleList(
            _conv_bn_relu(b + s, d) for b, s, d in zip(below, ch[-2::-1], dec[::-1], strict=True)
        )
        self.head = nn.Conv2d(dec[0], 1, 1)

    def forward(self, x: Tensor) -> Tensor:
        """``(B, 3, H, W)`` images → ``(B, 1, H, W)`` logits."""
        feats = self.encoder(x)
        y = feats[-1]
        for block, skip in zip(self.decoder, feats[-2::-1], strict=True):
            y = F.interpolate(y, size=skip.shape[-2:], mode="bilinear", align_corners=False)
            y = block(torch.cat([y, skip], 1))
        return F.interpolate(self.head(y), size=x.shape[-2:], mode="bilinear", align_corners=False)
