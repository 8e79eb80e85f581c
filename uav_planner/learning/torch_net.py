"""The heatmap U-Net run by torch: for a weights file (``.pt``) from ``uav-planner train``.

Speed, on purpose: every convolution–batch-norm pair is folded into one convolution (exact in eval
mode) and the network is put in channels-last memory layout, which oneDNN's CPU convolutions run
faster (about 8.5 ms → 5.5 ms best case on this 2-core machine for the compact model, measured
interleaved in one process). Threads: ``threads`` intra-op threads (more than the cores only adds
contention) and one inter-op thread (one small graph, nothing to run side by side). Both are
process-wide torch settings; the inter-op count can only be set before torch's first parallel
work, so it is left alone if that has happened.
"""

from __future__ import annotations

import logging

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

from .unet import UNet

log = logging.getLogger(__name__)


def fold_batch_norm(net: nn.Module) -> nn.Module:
    """Fold each ``Conv2d`` + ``BatchNorm2d`` pair in an ``nn.Sequential`` into one ``Conv2d``.

    The batch norm must directly follow the convolution. In place; ``net`` must be in eval mode.
    Outputs agree to about 1e-5.
    """
    for module in list(net.modules()):
        if not isinstance(module, nn.Sequential):
            continue
        layers = list(module)
        folded: list[nn.Module] = []
        i = 0
        while i < len(layers):
            a, b = layers[i], layers[i + 1] if i + 1 < len(layers) else None
            if isinstance(a, nn.Conv2d) and isinstance(b, nn.BatchNorm2d):
                folded.append(fuse_conv_bn_eval(a, b))
                i += 2
            else:
                folded.append(a)
                i += 1
        if len(folded) < len(layers):
            for name in list(module._modules):
                del module._modules[name]
            for j, layer in enumerate(folded):
                module.add_module(str(j), layer)
    return net


class TorchNet:
    """A U-Net, batch norms folded, channels-last, that maps one image to path probabilities.

    Parameters
    ----------
    net
        The network (any mode; it is put in eval mode).
    threads
        torch intra-op threads (a process-wide setting).
    """

    runtime = "torch"
    """The runtime's name, for messages and benchmarks."""

    def __init__(self, net: UNet, threads: int) -> None:
        # Module.to accepts memory_format at run time; torch's type stubs omit it.
        self.net: nn.Module = fold_batch_norm(net.eval()).to(
            memory_format=torch.channels_last  # type: ignore[call-overload]
        )
        self.threads = threads
        torch.set_num_threads(threads)
        try:
            torch.set_num_interop_threads(1)
        except RuntimeError:  # already fixed by earlier parallel work in this process
            log.debug(
                "torch inter-op threads already %d; left alone", torch.get_num_interop_threads()
            )

    def __call__(self, image: NDArray[np.float32]) -> NDArray[np.float32]:
        """``(224, 224)`` float32 probabilities of a ``(3, 224, 224)`` float32 image."""
        x = torch.from_numpy(np.ascontiguousarray(image, dtype=np.float32))[None]
        x = x.contiguous(memory_format=torch.channels_last)
        with torch.inference_mode():
            p = torch.sigmoid(self.net(x))[0, 0]
        return p.numpy().astype(np.float32, copy=False)
