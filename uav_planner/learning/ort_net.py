"""The heatmap U-Net run by ONNX Runtime: the shipped model, and any ``.onnx`` file.

Why not torch: importing torch takes about a second (most of a command-line plan's start-up),
ONNX Runtime a twentieth of that, and one forward pass of the compact U-Net takes about as long in
either (`python benchmarks/bench_infer.py --runtime both`). A graph for it takes one
``(1, 3, 224, 224)`` float32 image and gives ``(1, 1, 224, 224)`` path probabilities (the
sigmoid inside the graph), as :func:`~.export.export_onnx` writes it.

Threads, on purpose: ``threads`` intra-op threads, one inter-op thread, and no spinning: by
default ONNX Runtime's idle workers spin for a while after each run, which on this 2-core machine
took about 40 ms of CPU from the search that follows the inference.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnxruntime as ort
from numpy.typing import NDArray

from ..errors import ModelError
from ..geometry.raster import GRID_SIZE
from .registry import check_file

IMAGE_SHAPE = (1, 3, GRID_SIZE, GRID_SIZE)
"""The graph's input: one map image."""

HEATMAP_SHAPE = (1, 1, GRID_SIZE, GRID_SIZE)
"""The graph's output: one map of path probabilities."""


def _options(threads: int) -> ort.SessionOptions:
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    options.add_session_config_entry("session.inter_op.allow_spinning", "0")
    options.log_severity_level = 3  # errors only: its warnings are not the user's business
    return options


def _first_line(e: Exception) -> str:
    """The first line of an ONNX Runtime error (its messages run over many), at most 200 chars."""
    return (str(e).splitlines() or [type(e).__name__])[0][:200]


def _fits(shape: list[object], want: tuple[int, ...]) -> bool:
    """Whether a graph's declared shape takes ``want`` (a named dimension takes any size)."""
    return len(shape) == len(want) and all(
        not isinstance(d, int) or d == w for d, w in zip(shape, want, strict=True)
    )


class OrtNet:
    """An ONNX Runtime session of a heatmap graph that maps one image to path probabilities.

    Parameters
    ----------
    path
        The ``.onnx`` file.
    sha256
        Its expected hex digest (a shipped file), or ``None`` (a file of your own).
    hint
        What to do about a missing or damaged file, for the messages.
    threads
        Intra-op threads of this session.

    Raises
    ------
    ModelError
        Missing file, checksum mismatch, not a loadable ONNX graph, or a graph whose input or
        output is not a heatmap model's (the message names the file and the shapes).
    """

    runtime = "onnxruntime"
    """The runtime's name, for messages and benchmarks."""

    def __init__(self, path: Path, sha256: str | None, hint: str, threads: int) -> None:
        check_file(path, sha256, hint, "model")
        try:
            self.session = ort.InferenceSession(
                str(path), _options(threads), providers=["CPUExecutionProvider"]
            )
        except Exception as e:  # ONNX Runtime raises its own types for unreadable graphs
            raise ModelError(
                f"{path}: not a loadable ONNX model ({_first_line(e)}; {hint})"
            ) from None
        inputs, outputs = self.session.get_inputs(), self.session.get_outputs()
        if not (
            len(inputs) == 1
            and inputs[0].type == "tensor(float)"
            and _fits(inputs[0].shape, IMAGE_SHAPE)
            and len(outputs) == 1
            and _fits(outputs[0].shape, HEATMAP_SHAPE)
        ):
            got = ", ".join(f"{a.name} {a.type} {a.shape}" for a in inputs)
            put = ", ".join(f"{a.name} {a.type} {a.shape}" for a in outputs)
            raise ModelError(
                f"{path}: not a heatmap model: it takes {got} and gives {put}, not one "
                f"float {list(IMAGE_SHAPE)} image and one {list(HEATMAP_SHAPE)} heatmap"
            )
        self.input = inputs[0].name
        self.threads = threads

    def __call__(self, image: NDArray[np.float32]) -> NDArray[np.float32]:
        """``(224, 224)`` float32 probabilities of a ``(3, 224, 224)`` float32 image."""
        x = np.ascontiguousarray(image, dtype=np.float32)[None]
        try:
            (p,) = self.session.run(None, {self.input: x})
        except Exception as e:  # a graph that loads but cannot run this input
            raise ModelError(f"the ONNX model failed on a map image ({_first_line(e)})") from None
        if np.shape(p) != HEATMAP_SHAPE:
            raise ModelError(f"the ONNX model gave shape {np.shape(p)}, not {HEATMAP_SHAPE}")
        return np.asarray(p[0, 0], dtype=np.float32)
