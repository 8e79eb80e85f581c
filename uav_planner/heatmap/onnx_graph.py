"""What an ``.onnx`` file asks ONNX Runtime to do, checked before a session is built.

A model given with ``--weights`` is a program: a ``Loop`` runs forever, an ``Expand`` of a 296-byte
file allocates gigabytes, names carry terminal escapes. ONNX Runtime cannot list a graph's ops
without building a session (which already allocates constants), so the file is read here, by a
minimal protobuf reader of the ``ModelProto`` fields that matter (``onnx.proto``), and a graph is
accepted only if it is built as a heatmap U-Net is:

- only the ops of the U-Nets ``uav-planner export-model`` writes
  (:data:`~.onnx_limits.ALLOWED_OPS`), default domain, no subgraphs, no local functions, no
  external or sparse data;
- float32 (and, for shapes, int64) tensors only; one float32 ``(1, 3, 224, 224)`` input and one
  float32 ``(1, 1, 224, 224)`` output;
- every tensor's shape follows from the input's fixed shape (each op's shape rule is applied in
  order, with the values of small int64/float constants, as ONNX shape inference with data
  propagation does), and the graph stays within :data:`~.onnx_limits.MAX_TENSOR_ELEMENTS` per
  tensor, :data:`~.onnx_limits.MAX_ACTIVATION_ELEMENTS` in all,
  :data:`~.onnx_limits.MAX_CONV_MACS` multiply-adds and
  :data:`~.onnx_limits.MAX_INITIALIZER_BYTES` of constants.

The protobuf reader is :mod:`.onnx_proto`, the ops' shape rules :mod:`.onnx_shapes`, the limits
and op tables :mod:`.onnx_limits`; this module checks a graph read against them, in order.

Why not the ``onnx`` package: importing it takes 0.84-1.17 s (``python -X importtime -c "import
onnx"``, three runs), five to seven times ONNX Runtime's 0.16 s, and it is 21 MB; a
command-line plan would pay that on every start for a check that needs a few message fields.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import MissionFileError, ModelError
from ..io.checks import file_name, read_bytes
from .onnx_limits import (
    _ATTRIBUTES,
    ALLOWED_OPS,
    FLOAT,
    INPUT_SHAPE,
    MAX_MODEL_BYTES,
    MAX_TENSOR_ELEMENTS,
    OUTPUT_SHAPE,
)
from .onnx_proto import (
    _attribute,
    _dtype,
    _fields,
    _Graph,
    _Malformed,
    _model,
    _Node,
    _shown,
    _tensor,
    _text,
    _Value,
)
from .onnx_shapes import _Shape, _Walk

# -- the ops and their attributes ----------------------------------------------------------------


def _allowed(node: _Node) -> None:
    if node.domain not in ("", "ai.onnx") or node.op not in ALLOWED_OPS:
        domain = f" of domain {_shown(node.domain)}" if node.domain else ""
        raise ModelError(
            f"node {_shown(node.name)} is op {_shown(node.op)}{domain}, not an op of a heatmap "
            f"U-Net ({', '.join(sorted(ALLOWED_OPS))})"
        )


def _attributes(node: _Node) -> None:
    for a in node.attributes:
        _attribute(node, a)
    extra = set(node.ints) | set(node.floats) | set(node.strings) | set(node.tensors)
    extra -= _ATTRIBUTES.get(node.op, set())
    if extra:
        raise ModelError(
            f"node {_shown(node.name)} ({node.op}) has attribute {_shown(sorted(extra)[0])}, "
            "which the U-Nets' graphs do not use"
        )


# -- the check ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class GraphCost:
    """What a checked graph costs one forward pass.

    Attributes
    ----------
    nodes
        Nodes in the graph.
    constant_bytes
        Bytes of initializers and Constant nodes.
    elements
        Elements of all tensors the graph makes (float32: 4 bytes each), an upper bound of the
        activation memory.
    conv_macs
        Multiply-adds of its convolutions.
    """

    nodes: int
    constant_bytes: int
    elements: int
    conv_macs: int


def _fits(dims: list[int | None] | None, want: tuple[int, ...]) -> bool:
    """Whether declared dims take ``want`` (a named dimension takes any size)."""
    return (
        dims is not None
        and len(dims) == len(want)
        and all(d is None or d == w for d, w in zip(dims, want, strict=True))
    )


def _io(v: _Value) -> str:
    dims = "?" if v.dims is None else [("?" if d is None else d) for d in v.dims]
    return f"{_shown(v.name)} {_dtype(v.dtype)} {dims}"


def _name(tensor: memoryview) -> str:
    """A TensorProto's name, without reading the rest of it."""
    return next((_text(v) for n, _w, v in _fields(tensor) if n == 8), "")


def _check(graph: _Graph) -> GraphCost:
    """The graph's cost; refused at its first departure from a heatmap U-Net's build.

    In order: its input and output, its ops, their attributes and constants, then the shape of
    every tensor, node by node.
    """
    constants = {_name(t) for t in graph.initializers}
    inputs = [v for v in graph.inputs if v.name not in constants]
    image = inputs[0] if len(inputs) == 1 else None
    out = graph.outputs[0] if len(graph.outputs) == 1 else None
    if (
        image is None
        or out is None
        or image.dtype != FLOAT
        or out.dtype != FLOAT
        or not _fits(image.dims, INPUT_SHAPE)
        or not _fits(out.dims, OUTPUT_SHAPE)
    ):
        got = ", ".join(_io(v) for v in inputs) or "nothing"
        put = ", ".join(_io(v) for v in graph.outputs) or "nothing"
        raise ModelError(
            f"it takes {got} and gives {put}, not one float32 {list(INPUT_SHAPE)} image and "
            f"one float32 {list(OUTPUT_SHAPE)} heatmap"
        )
    for v in graph.declared:
        if v.dims is not None and math.prod(d or 1 for d in v.dims) > MAX_TENSOR_ELEMENTS:
            raise ModelError(f"tensor {_io(v)} is declared over {MAX_TENSOR_ELEMENTS} elements")
    for node in graph.nodes:
        _allowed(node)
    for node in graph.nodes:
        _attributes(node)
    walk = _Walk()
    for buf in graph.initializers:
        t = _tensor(buf)
        walk.known[t.name] = walk.constant(t)
    walk.known[image.name] = _Shape(FLOAT, INPUT_SHAPE)
    for node in graph.nodes:
        walk.node(node)
    result = walk.get(out.name, _Node(name=out.name, op="output"))
    if result.dtype != FLOAT or result.dims != OUTPUT_SHAPE:
        raise ModelError(
            f"its output {_shown(out.name)} is {_dtype(result.dtype)} {list(result.dims)}, not "
            f"float32 {list(OUTPUT_SHAPE)}"
        )
    return GraphCost(len(graph.nodes), walk.constant_bytes, walk.elements, walk.macs)


def read_model(path: Path) -> tuple[bytes, GraphCost]:
    """Read an ``.onnx`` file and check that it is a heatmap U-Net's graph (module docstring).

    Parameters
    ----------
    path
        The file (a regular file of at most :data:`MAX_MODEL_BYTES` bytes).

    Returns
    -------
    bytes, GraphCost
        The file's bytes (for ONNX Runtime, so that it runs what was checked) and what it costs.

    Raises
    ------
    ModelError
        One line naming the file and the first thing that is not a heatmap model's; every name
        from the file in it escaped.
    """
    where = file_name(path)
    try:
        data = read_bytes(path, MAX_MODEL_BYTES, "model")
    except MissionFileError as e:
        raise ModelError(str(e)) from None
    try:
        cost = _check(_model(memoryview(data)))
    except _Malformed as e:
        raise ModelError(f"{where}: not a loadable ONNX model ({e})") from None
    except ModelError as e:
        raise ModelError(f"{where}: not a heatmap model: {e}") from None
    return data, cost
