"""Heatmap inference for the neural planners: load a model once, predict one map at a time.

Thread settings, on purpose: inference uses :data:`INFER_THREADS` intra-op threads (this machine
has 2 cores; more threads than cores only adds contention) and one inter-op thread (one small
graph, nothing to run side by side). Both are process-wide torch settings, set when a model is
loaded; the inter-op count can only be set before torch's first parallel work, so it is left alone
if that has happened.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray

from ..errors import ModelError
from ..geometry.raster import GRID_SIZE
from .unet import UNet
from .weights import Weights, load_model

log = logging.getLogger(__name__)

INFER_THREADS = 2
"""torch intra-op threads for inference."""


def _set_threads(threads: int) -> None:
    torch.set_num_threads(threads)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:  # already fixed by earlier parallel work in this process
        log.debug("torch inter-op threads already set; left at %d", torch.get_num_interop_threads())


class HeatmapModel:
    """A U-Net in eval mode on the CPU that turns a map image into path probabilities.

    Build it with :meth:`load`; call :meth:`predict` once per planning query.
    """

    def __init__(self, net: UNet, name: str, threads: int = INFER_THREADS) -> None:
        self.net = net.eval()
        self.name = name
        self.threads = threads
        _set_threads(threads)

    @classmethod
    def load(
        cls,
        weights: Weights | str = Weights.DEFAULT,
        *,
        path: Path | None = None,
        threads: int = INFER_THREADS,
    ) -> HeatmapModel:
        """Load shipped weights (checked by sha256), or any weights file given as ``path``.

        Parameters
        ----------
        weights
            A :class:`~.weights.Weights` member or name; the default model when omitted.
        path
            A weights file of your own (from ``uav-planner train``); no checksum is expected.
        threads
            torch intra-op threads.

        Raises
        ------
        ModelError
            Missing, corrupt or mismatched weights (the message names the file and how to make
            one).
        """
        if path is not None:
            return cls(load_model(Path(path)), str(path), threads)
        w = Weights.resolve(weights)
        return cls(load_model(w.path, w.value.sha256), w.name, threads)

    def predict(self, image: NDArray[np.float32]) -> NDArray[np.float32]:
        """Path probability per cell.

        Parameters
        ----------
        image
            ``(3, 224, 224)`` float32 map image (:func:`~uav_planner.geometry.raster.unet_image`).

        Returns
        -------
        numpy.ndarray
            ``(224, 224)`` float32 sigmoid probabilities in ``[0, 1]``, indexed ``[row, col]`` as
            the raster.

        Raises
        ------
        ModelError
            ``image`` has the wrong shape.
        """
        shape = (3, GRID_SIZE, GRID_SIZE)
        if np.shape(image) != shape:
            raise ModelError(f"heatmap input must have shape {shape}, not {np.shape(image)}")
        x = torch.from_numpy(np.ascontiguousarray(image, dtype=np.float32))[None]
        with torch.inference_mode():
            p = torch.sigmoid(self.net(x))[0, 0]
        return p.numpy().astype(np.float32, copy=False)
