"""Export heatmap weights to the ONNX graph that the planners run (``uav-planner export-model``).

The graph is the U-Net of a weights file with its batch norms folded into the convolutions and
the sigmoid appended: ``image`` ``(1, 3, 224, 224)`` float32 in, ``heatmap`` ``(1, 1, 224, 224)``
probabilities out (opset 17, torch's TorchScript exporter; the ``onnx`` package must be installed,
``pip install "uav-planner[train]"``). Before it is written, ONNX Runtime runs it beside torch
on the images of the bundled missions (the 15 benchmark maps and the demo's), and the two must
agree to :data:`AGREEMENT`.
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from ..errors import ModelError
from ..geometry.raster import GRID_SIZE, unet_image
from ..geometry.workspace import Workspace
from ..heatmap.ort_net import OrtNet
from ..io import load_mission
from ..io.atomic import write_bytes
from ..shipped import shipped_path
from .torch_net import TorchNet, fold_batch_norm
from .unet import UNet

OPSET = 17
"""ONNX opset of the exported graph (ONNX Runtime 1.14 and later run it)."""

AGREEMENT = 1e-4
"""Largest difference between torch's and ONNX Runtime's probabilities that an export accepts."""


class _Probabilities(nn.Module):
    """A U-Net followed by the sigmoid: probabilities, not logits."""

    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        self.net = net

    def forward(self, x: Tensor) -> Tensor:
        """``(1, 3, H, W)`` images → ``(1, 1, H, W)`` probabilities."""
        return torch.sigmoid(self.net(x))


def _export_graph(net: UNet, path: Path) -> None:
    """Write the ONNX graph of a network (batch norms folded, sigmoid appended) to ``path``.

    Raises
    ------
    ModelError
        The ``onnx`` package, which torch's exporter needs, is not installed.
    """
    try:
        import onnx  # noqa: F401  (torch's exporter imports it; checked here for a clear message)
    except ImportError:
        raise ModelError(
            'exporting to ONNX needs the onnx package: pip install "uav-planner[train]"'
        ) from None
    model = _Probabilities(fold_batch_norm(net.eval())).eval()
    with warnings.catch_warnings():
        # torch announces that its TorchScript exporter will give way to the dynamo one, which
        # needs onnxscript as well; this one writes the same small graph.
        warnings.simplefilter("ignore")
        torch.onnx.export(
            model,
            (torch.zeros(1, 3, GRID_SIZE, GRID_SIZE),),
            path,
            dynamo=False,
            opset_version=OPSET,
            input_names=["image"],
            output_names=["heatmap"],
        )


def bundled_images() -> list[np.ndarray]:
    """The U-Net images of the bundled missions: the benchmark maps and the demo's mission."""
    files = [*sorted(shipped_path("missions", "bench").glob("*.json"))]
    files.append(shipped_path("missions", "default.plan"))
    images = []
    for f in files:
        mission = load_mission(f)
        ws = Workspace.from_mission(mission)
        images.append(unet_image(ws, ws.mission_query(mission)))
    return images


def export_onnx(out: Path, net: UNet, images: list[np.ndarray] | None = None) -> float:
    """Write a network's ONNX graph to ``out`` (atomically) after checking it against torch.

    Parameters
    ----------
    out
        The ``.onnx`` file to write.
    net
        The network (put in eval mode; its batch norms are folded in place).
    images
        ``(3, 224, 224)`` float32 map images both runtimes must agree on; by default
        :func:`bundled_images`.

    Returns
    -------
    float
        The largest difference between the two runtimes' probabilities over ``images``.

    Raises
    ------
    ModelError
        ``onnx`` missing, or the runtimes disagree by more than :data:`AGREEMENT`.
    """
    images = bundled_images() if images is None else images
    with tempfile.TemporaryDirectory() as tmp:
        trial = Path(tmp) / out.name
        _export_graph(net, trial)
        reference = TorchNet(net, threads=torch.get_num_threads())
        exported = OrtNet(trial, None, "report this as a bug", threads=1)
        worst = max(float(np.abs(exported(x) - reference(x)).max()) for x in images)
        if not worst <= AGREEMENT:
            raise ModelError(
                f"{out}: the exported graph's heatmaps differ from torch's by {worst:.3g} "
                f"(over {AGREEMENT:g}); not written"
            )
        write_bytes(out, trial.read_bytes())
    return worst
