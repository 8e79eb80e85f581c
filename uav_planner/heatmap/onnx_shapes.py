"""The shape rules of a heatmap model's ops: each tensor's shape, node by node, and the costs.

Each op's rule takes its inputs' types, shapes and small constant values and gives its outputs'
(as ONNX shape inference with data propagation does); :class:`_Walk` applies them in the graph's
order and counts the elements, multiply-adds and constant bytes against the limits of
:mod:`.onnx_limits`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import ModelError
from .onnx_limits import (
    _ITEMSIZE,
    _MAX_VALUE_ELEMENTS,
    FLOAT,
    INT64,
    MAX_ACTIVATION_ELEMENTS,
    MAX_CONV_MACS,
    MAX_INITIALIZER_BYTES,
    MAX_TENSOR_ELEMENTS,
)
from .onnx_proto import _Node, _shown, _Tensor


@dataclass
class _Shape:
    """What is known of a tensor while the graph is walked: type, shape, small values."""

    dtype: int
    dims: tuple[int, ...]
    values: NDArray[np.float64] | None = None


class _Walk:
    """The graph's tensors' shapes, node by node, with the totals that bound its cost."""

    def __init__(self) -> None:
        self.known: dict[str, _Shape] = {"": _Shape(0, ())}  # "" names an omitted input
        self.elements = 0
        self.macs = 0
        self.constant_bytes = 0

    def constant(self, t: _Tensor) -> _Shape:
        """A constant's shape and values, counted against :data:`MAX_INITIALIZER_BYTES`."""
        self.constant_bytes += math.prod(t.dims) * _ITEMSIZE[t.dtype]
        if self.constant_bytes > MAX_INITIALIZER_BYTES:
            raise ModelError(f"the graph holds over {MAX_INITIALIZER_BYTES} bytes of constants")
        return _Shape(t.dtype, tuple(t.dims), t.values)

    def put(self, name: str, s: _Shape, node: _Node) -> None:
        if name in self.known:
            raise ModelError(f"tensor {_shown(name)} is written twice")
        n = math.prod(s.dims)
        if any(d < 0 for d in s.dims) or n > MAX_TENSOR_ELEMENTS:
            raise ModelError(
                f"node {_shown(node.name)} ({node.op}) makes a tensor of shape {list(s.dims)}, "
                f"over {MAX_TENSOR_ELEMENTS} elements"
            )
        self.elements += n
        if self.elements > MAX_ACTIVATION_ELEMENTS:
            raise ModelError(
                f"the graph's tensors hold over {MAX_ACTIVATION_ELEMENTS} elements in all"
            )
        self.known[name] = s

    def get(self, name: str, node: _Node) -> _Shape:
        if name not in self.known:
            raise ModelError(
                f"node {_shown(node.name)} ({node.op}) reads {_shown(name)} before it is made"
            )
        return self.known[name]

    def node(self, node: _Node) -> None:
        ins = [self.get(n, node) for n in node.inputs]
        outs = _RULES[node.op](self, node, ins)
        if len(node.outputs) != len(outs):
            raise ModelError(
                f"node {_shown(node.name)} ({node.op}) has {len(node.outputs)} outputs, "
                f"not {len(outs)}"
            )
        for name, s in zip(node.outputs, outs, strict=True):
            self.put(name, s, node)


def _need(node: _Node, ok: bool, what: str) -> None:
    if not ok:
        raise ModelError(f"node {_shown(node.name)} ({node.op}): {what}")


def _floats(node: _Node, ins: list[_Shape], count: int) -> None:
    _need(node, len(ins) == count, f"takes {count} inputs, not {len(ins)}")
    _need(node, all(s.dtype == FLOAT for s in ins), "takes float32 tensors only")


def _same(walk: _Walk, node: _Node, ins: list[_Shape]) -> list[_Shape]:
    _floats(node, ins, 1)
    return [_Shape(FLOAT, ins[0].dims)]


def _identity(walk: _Walk, node: _Node, ins: list[_Shape]) -> list[_Shape]:
    _need(node, len(ins) == 1, "takes one input")
    return [ins[0]]


def _add(walk: _Walk, node: _Node, ins: list[_Shape]) -> list[_Shape]:
    _floats(node, ins, 2)
    try:
        dims = np.broadcast_shapes(ins[0].dims, ins[1].dims)
    except ValueError:
        raise ModelError(
            f"node {_shown(node.name)} (Add): shapes {list(ins[0].dims)} and "
            f"{list(ins[1].dims)} do not broadcast"
        ) from None
    return [_Shape(FLOAT, tuple(int(d) for d in dims))]


def _window(node: _Node, x: tuple[int, ...], kernel: list[int], ceil: bool) -> tuple[int, ...]:
    """Output height and width of a convolution or pooling window over ``x``'s last two axes."""
    _need(node, node.strings.get("auto_pad", "NOTSET") == "NOTSET", "auto_pad is not used")
    strides = node.ints.get("strides", [1, 1])
    dilations = node.ints.get("dilations", [1, 1])
    pads = node.ints.get("pads", [0, 0, 0, 0])
    _need(
        node,
        len(kernel) == len(strides) == len(dilations) == 2 and len(pads) == 4,
        "a 2-D window needs two kernel sizes, strides and dilations and four pads",
    )
    _need(node, all(1 <= v <= 4096 for v in [*kernel, *strides, *dilations]), "bad window")
    _need(node, all(0 <= p <= 4096 for p in pads), "bad pads")
    out = []
    for k in range(2):
        span = x[2 + k] + pads[k] + pads[k + 2] - dilations[k] * (kernel[k] - 1) - 1
        _need(node, span >= 0, f"the window is larger than the padded input {list(x)}")
        steps = -(-span // strides[k]) if ceil else span // strides[k]
        out.append(steps + 1)
    return tuple(out)


def _conv(walk: _Walk, node: _Node, ins: list[_Shape]) -> list[_Shape]:
    _need(node, len(ins) in (2, 3), "takes an input, weights and a bias")
    _floats(node, ins, len(ins))
    x, w = ins[0].dims, ins[1].dims
    group = node.ints.get("group", [1])[0]
    _need(node, len(x) == 4 and len(w) == 4, "a 2-D convolution takes 4-D input and weights")
    _need(node, group >= 1 and x[1] == w[1] * group and w[0] % group == 0, "channels disagree")
    _need(node, node.ints.get("kernel_shape", list(w[2:])) == list(w[2:]), "kernel disagrees")
    _need(node, len(ins) == 2 or ins[2].dims == (w[0],), "the bias has one value per channel")
    h, wd = _window(node, x, list(w[2:]), ceil=False)
    out = (x[0], w[0], h, wd)
    walk.macs += math.prod(out) * w[1] * w[2] * w[3]
    if walk.macs > MAX_CONV_MACS:
        raise ModelError(f"the graph's convolutions take over {MAX_CONV_MACS:.0e} multiply-adds")
    return [_Shape(FLOAT, out)]


def _maxpool(walk: _Walk, node: _Node, ins: list[_Shape]) -> list[_Shape]:
    _floats(node, ins, 1)
    x = ins[0].dims
    _need(node, len(x) == 4, "takes a 4-D input")
    ceil = node.ints.get("ceil_mode", [0])[0] == 1
    h, w = _window(node, x, node.ints.get("kernel_shape", []), ceil)
    return [_Shape(FLOAT, (x[0], x[1], h, w))]


def _axis(node: _Node, axis: int, rank: int) -> int:
    _need(node, -rank <= axis < rank, f"axis {axis} of a rank-{rank} tensor")
    return axis % rank


def _concat(walk: _Walk, node: _Node, ins: list[_Shape]) -> list[_Shape]:
    _need(node, len(ins) >= 1 and len({s.dtype for s in ins}) == 1, "takes tensors of one type")
    rank = len(ins[0].dims)
    _need(node, rank >= 1 and all(len(s.dims) == rank for s in ins), "takes tensors of one rank")
    axis = _axis(node, node.ints.get("axis", [0])[0], rank)
    rest = {s.dims[:axis] + s.dims[axis + 1 :] for s in ins}
    _need(node, len(rest) == 1, "shapes disagree off the axis")
    dims = list(ins[0].dims)
    dims[axis] = sum(s.dims[axis] for s in ins)
    values = None
    if all(s.values is not None for s in ins) and math.prod(dims) <= _MAX_VALUE_ELEMENTS:
        values = np.concatenate([s.values for s in ins if s.values is not None], axis=axis)
    return [_Shape(ins[0].dtype, tuple(dims), values)]


def _shape_of(walk: _Walk, node: _Node, ins: list[_Shape]) -> list[_Shape]:
    _need(node, len(ins) == 1, "takes one input")
    dims = ins[0].dims
    start = node.ints.get("start", [0])[0]
    end = node.ints.get("end", [len(dims)])[0]
    values = np.asarray(dims[slice(start, end)], dtype=np.float64)
    return [_Shape(INT64, (len(values),), values)]


def _known(node: _Node, s: _Shape, what: str) -> NDArray[np.float64]:
    _need(node, s.values is not None and s.values.ndim == 1, f"{what} must follow from constants")
    assert s.values is not None
    return s.values


def _slice(walk: _Walk, node: _Node, ins: list[_Shape]) -> list[_Shape]:
    _need(node, 3 <= len(ins) <= 5, "takes data, starts, ends, axes and steps")
    data = ins[0]
    rank = len(data.dims)
    starts, ends = (_known(node, s, "its bounds").astype(np.int64) for s in ins[1:3])
    given = len(ins) > 3 and ins[3].dims != ()
    axes = _known(node, ins[3], "its axes").astype(np.int64) if given else np.arange(len(starts))
    given = len(ins) > 4 and ins[4].dims != ()
    steps = _known(node, ins[4], "its steps").astype(np.int64) if given else np.ones_like(starts)
    _need(node, len(starts) == len(ends) == len(axes) == len(steps), "bounds disagree")
    _need(node, bool((steps != 0).all()), "a step of 0")
    cuts = [slice(None)] * rank
    for a, b, e, st in zip(axes, starts, ends, steps, strict=True):
        cuts[_axis(node, int(a), rank)] = slice(int(b), int(e), int(st))
    dims = tuple(len(range(*c.indices(d))) for c, d in zip(cuts, data.dims, strict=True))
    values = None if data.values is None else data.values[tuple(cuts)]
    return [_Shape(data.dtype, dims, values)]


def _resize(walk: _Walk, node: _Node, ins: list[_Shape]) -> list[_Shape]:
    _need(node, 2 <= len(ins) <= 4 and ins[0].dtype == FLOAT, "takes a float32 image and sizes")
    x = ins[0].dims
    if len(ins) == 4 and ins[3].dims != ():
        sizes = _known(node, ins[3], "its output sizes")
        dims = tuple(int(v) for v in sizes)
    else:
        _need(node, len(ins) >= 3 and ins[2].dims != (), "needs scales or sizes")
        scales = _known(node, ins[2], "its scales")
        _need(node, bool(np.isfinite(scales).all() and (scales > 0).all()), "bad scales")
        _need(node, len(scales) == len(x), "one scale per axis")
        dims = tuple(
            int(min(math.floor(d * s), MAX_TENSOR_ELEMENTS + 1))
            for d, s in zip(x, scales, strict=True)
        )
    _need(node, len(dims) == len(x), f"sizes {list(dims)} for a rank-{len(x)} image")
    return [_Shape(FLOAT, dims)]


def _constant_node(walk: _Walk, node: _Node, ins: list[_Shape]) -> list[_Shape]:
    _need(node, not ins and "value" in node.tensors, "a constant has one tensor value")
    return [walk.constant(node.tensors["value"])]


_RULES = {
    "Constant": _constant_node,
    "Conv": _conv,
    "Relu": _same,
    "Sigmoid": _same,
    "Identity": _identity,
    "Add": _add,
    "MaxPool": _maxpool,
    "Concat": _concat,
    "Shape": _shape_of,
    "Slice": _slice,
    "Resize": _resize,
}
