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
from ..io.checks import file_name, printable
from .onnx_graph import GraphCost, read_model
from .onnx_limits import OUTPUT_SHAPE
from .registry import check_file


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
        Missing file, checksum mismatch, not a loadable ONNX graph, or a graph that is not built
        as a heatmap model is (:func:`~.onnx_graph.read_model`: ops, types, shapes, size).
    """

    runtime = "onnxruntime"
    """The runtime's name, for messages and benchmarks."""

    cost: GraphCost
    """What one forward pass of the graph costs (checked within bounds before loading)."""

    def __init__(self, path: Path, sha256: str | None, hint: str, threads: int) -> None:
        check_file(path, sha256, hint, "model")
        data, self.cost = read_model(path)  # before ONNX Runtime builds anything from it
        try:
            self.session = ort.InferenceSession(
                data, _options(threads), providers=["CPUExecutionProvider"]
            )
        except Exception as e:  # ONNX Runtime raises its own types for unreadable graphs
            raise ModelError(
                f"{file_name(path)}: not a loadable ONNX model "
                f"({printable(_first_line(e), 200)}; {hint})"
            ) from None
        self.input = self.session.get_inputs()[0].name
        self.threads = threads

    def __call__(self, image: NDArray[np.float32]) -> NDArray[np.float32]:
        """``(224, 224)`` float32 probabilities of a ``(3, 224, 224)`` float32 image."""
        x = np.ascontiguousarray(image, dtype=np.float32)[None]
        try:
            (p,) = self.session.run(None, {self.input: x})
        except Exception as e:  # a graph that loads but cannot run this input
            raise ModelError(
                f"the ONNX model failed on a map image ({printable(_first_line(e), 200)})"
            ) from None
        if np.shape(p) != OUTPUT_SHAPE or np.asarray(p).dtype != np.float32:
            raise ModelError(
                f"the ONNX model gave {np.asarray(p).dtype} {np.shape(p)}, not float32 "
                f"{OUTPUT_SHAPE}"
            )
        return np.asarray(p[0, 0], dtype=np.float32)
