"""A minimal reader of the ONNX protobuf: the ``ModelProto`` fields a heatmap model's check needs.

The wire format (varints, fixed-size and length-delimited fields) and the messages
(``ModelProto``, ``GraphProto``, ``NodeProto``, ``AttributeProto``, ``TensorProto``,
``ValueInfoProto``) as ``onnx.proto`` lays them out. What no heatmap model holds (external or
sparse data, local functions, subgraph attributes, other types) is refused as it is read.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..errors import ModelError
from ..io.checks import printable
from .onnx_limits import (
    _DTYPE_NAMES,
    _ITEMSIZE,
    _MAX_VALUE_ELEMENTS,
    FLOAT,
    MAX_INITIALIZER_BYTES,
    MAX_NODES,
    OPSETS,
)

# -- protobuf wire format ------------------------------------------------------------------------


class _Malformed(Exception):
    """The bytes are not a protobuf message of the expected layout."""


def _varint(buf: memoryview, i: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        if i >= len(buf) or shift > 63:
            raise _Malformed("a truncated or overlong varint")
        b = buf[i]
        i += 1
        value |= (b & 0x7F) << shift
        shift += 7
        if b < 0x80:
            return value, i


def _fields(buf: memoryview) -> Iterator[tuple[int, int, int | memoryview]]:
    """``(field number, wire type, value)`` of each field: an int, or the bytes of a length run."""
    i = 0
    while i < len(buf):
        key, i = _varint(buf, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(buf, i)
            yield number, wire, value
        elif wire in (1, 5):
            size = 8 if wire == 1 else 4
            if i + size > len(buf):
                raise _Malformed("a truncated fixed-size field")
            yield number, wire, int.from_bytes(buf[i : i + size], "little")
            i += size
        elif wire == 2:
            size, i = _varint(buf, i)
            if i + size > len(buf):
                raise _Malformed("a length past the end of its message")
            yield number, wire, buf[i : i + size]
            i += size
        else:
            raise _Malformed(f"wire type {wire}")


def _int64(value: int) -> int:
    return value - 2**64 if value >= 2**63 else value


def _ints(wire: int, value: int | memoryview) -> list[int]:
    """A repeated int64 field's values, packed or not."""
    if isinstance(value, int):
        return [_int64(value)]
    out, i = [], 0
    while i < len(value):
        v, i = _varint(value, i)
        out.append(_int64(v))
    return out


def _text(value: int | memoryview) -> str:
    if isinstance(value, int):
        raise _Malformed("a number where a string belongs")
    return bytes(value).decode("utf-8", errors="replace")


def _message(value: int | memoryview) -> memoryview:
    if isinstance(value, int):
        raise _Malformed("a number where a message belongs")
    return value


# -- the messages ------------------------------------------------------------------------------


@dataclass
class _Tensor:
    """A TensorProto: its name, type, shape, and its values where small (else None)."""

    name: str = ""
    dtype: int = 0
    dims: list[int] = field(default_factory=list)
    values: NDArray[np.float64] | None = None


@dataclass
class _Node:
    op: str = ""
    domain: str = ""
    name: str = ""
    inputs: list[str] = field(default_factory=list)
    outputs: list[str] = field(default_factory=list)
    ints: dict[str, list[int]] = field(default_factory=dict)
    floats: dict[str, float] = field(default_factory=dict)
    strings: dict[str, str] = field(default_factory=dict)
    tensors: dict[str, _Tensor] = field(default_factory=dict)
    attributes: list[memoryview] = field(default_factory=list)
    """The AttributeProtos, read by :func:`_attributes` once the op is known to be allowed."""


@dataclass
class _Value:
    """A graph input or output (ValueInfoProto): name, element type, dims (None: named)."""

    name: str = ""
    dtype: int = 0
    dims: list[int | None] | None = None


@dataclass
class _Graph:
    nodes: list[_Node] = field(default_factory=list)
    initializers: list[memoryview] = field(default_factory=list)
    """TensorProtos, read by :func:`_tensor` once the graph's ops are known to be allowed."""
    inputs: list[_Value] = field(default_factory=list)
    outputs: list[_Value] = field(default_factory=list)
    declared: list[_Value] = field(default_factory=list)


def _tensor(buf: memoryview) -> _Tensor:
    """A TensorProto; its values are kept only for small float32/int64 tensors."""
    t = _Tensor()
    raw: memoryview | None = None
    typed: list[int | memoryview] = []
    for number, wire, value in _fields(buf):
        if number == 1:
            t.dims += _ints(wire, value)
        elif number == 2:
            t.dtype = int(value) if isinstance(value, int) else -1
        elif number == 8:
            t.name = _text(value)
        elif number == 9:
            raw = _message(value)
        elif number in (4, 7):  # float_data, int64_data; other types are refused below
            typed.append(value)
        elif number in (13, 14) and value:
            raise ModelError("data stored outside the file (external data) is not read")
    if t.dtype not in _ITEMSIZE:
        raise ModelError(
            f"tensor {_shown(t.name)} is {_dtype(t.dtype)}; a heatmap model has float32 "
            "weights and int64 shapes only"
        )
    if any(d < 0 for d in t.dims):
        raise ModelError(f"tensor {_shown(t.name)} has a negative dimension {t.dims}")
    count = math.prod(t.dims)
    size = _ITEMSIZE[t.dtype]
    if count * size > MAX_INITIALIZER_BYTES:
        raise ModelError(
            f"tensor {_shown(t.name)} of shape {t.dims} holds {count * size} bytes, over "
            f"{MAX_INITIALIZER_BYTES}"
        )
    if raw is not None:
        if len(raw) != count * size:
            raise ModelError(
                f"tensor {_shown(t.name)} of shape {t.dims} has {len(raw)} bytes of data, "
                f"not {count * size}"
            )
        data = np.frombuffer(raw, dtype="<f4" if t.dtype == FLOAT else "<i8")
    else:
        data = _typed(typed, t.dtype)
        if data.size != count:
            raise ModelError(
                f"tensor {_shown(t.name)} of shape {t.dims} has {data.size} values, not {count}"
            )
    if count <= _MAX_VALUE_ELEMENTS:
        t.values = data.astype(np.float64).reshape(t.dims)
    return t


def _typed(chunks: list[int | memoryview], dtype: int) -> NDArray[np.float64]:
    """``float_data`` (packed fixed32) or ``int64_data`` (packed varints) values."""
    if dtype == FLOAT:
        parts = []
        for c in chunks:
            blob = c.to_bytes(4, "little") if isinstance(c, int) else bytes(c)
            if len(blob) % 4:
                raise _Malformed("float data not a whole number of float32s")
            parts.append(np.frombuffer(blob, dtype="<f4"))
        return np.concatenate(parts).astype(np.float64) if parts else np.zeros(0)
    values = [v for c in chunks for v in _ints(0 if isinstance(c, int) else 2, c)]
    return np.asarray(values, dtype=np.float64)


def _attribute(node: _Node, buf: memoryview) -> None:
    name, kind = "", 0
    ints: list[int] = []
    f: float | None = None
    s: str | None = None
    t: _Tensor | None = None
    for number, wire, value in _fields(buf):
        if number == 1:
            name = _text(value)
        elif number == 20:
            kind = int(value) if isinstance(value, int) else -1
        elif number in (3, 8):
            ints += _ints(wire, value)
        elif number == 2 and isinstance(value, int):
            f = float(np.frombuffer(value.to_bytes(4, "little"), dtype="<f4")[0])
        elif number == 4:
            s = bytes(_message(value)).decode("utf-8", errors="replace")
        elif number == 5:
            t = _tensor(_message(value))
        elif number in (6, 10, 11, 14, 15, 21, 22, 23, 7, 9):
            what = "a subgraph, a list, a type or a reference"
            raise ModelError(
                f"node {_shown(node.name)} ({_shown(node.op)}) has attribute {_shown(name)} "
                f"holding {what}, which no heatmap model has"
            )
    if kind in (2, 7):
        node.ints[name] = ints
    elif kind == 1 and f is not None:
        node.floats[name] = f
    elif kind == 3 and s is not None:
        node.strings[name] = s
    elif kind == 4 and t is not None:
        node.tensors[name] = t
    else:
        raise ModelError(
            f"node {_shown(node.name)} ({_shown(node.op)}) has attribute {_shown(name)} of a "
            f"kind ({kind}) no heatmap model has"
        )


def _node(buf: memoryview) -> _Node:
    node = _Node()
    for number, _wire, value in _fields(buf):
        if number == 1:
            node.inputs.append(_text(value))
        elif number == 2:
            node.outputs.append(_text(value))
        elif number == 3:
            node.name = _text(value)
        elif number == 4:
            node.op = _text(value)
        elif number == 7:
            node.domain = _text(value)
        elif number == 5:
            node.attributes.append(_message(value))
    return node


def _value(buf: memoryview) -> _Value:
    v = _Value()
    for number, _wire, value in _fields(buf):
        if number == 1:
            v.name = _text(value)
        elif number == 2:
            for tn, _w, tv in _fields(_message(value)):
                if tn != 1:  # sequence, map, optional or sparse type
                    v.dtype = -1
                    continue
                for kn, _kw, kv in _fields(_message(tv)):
                    if kn == 1:
                        v.dtype = int(kv) if isinstance(kv, int) else -1
                    elif kn == 2:
                        v.dims = _shape(_message(kv))
    return v


def _shape(buf: memoryview) -> list[int | None]:
    dims: list[int | None] = []
    for number, _wire, value in _fields(buf):
        if number == 1:
            d: int | None = None
            for dn, dw, dv in _fields(_message(value)):
                if dn == 1:
                    d = _ints(dw, dv)[0]
            dims.append(d)
    return dims


def _graph(buf: memoryview) -> _Graph:
    g = _Graph()
    for number, _wire, value in _fields(buf):
        if number == 1:
            if len(g.nodes) >= MAX_NODES:
                raise ModelError(f"the graph has over {MAX_NODES} nodes")
            g.nodes.append(_node(_message(value)))
        elif number == 5:
            g.initializers.append(_message(value))
        elif number == 15:
            raise ModelError("the graph has sparse initializers, which no heatmap model has")
        elif number == 11:
            g.inputs.append(_value(_message(value)))
        elif number == 12:
            g.outputs.append(_value(_message(value)))
        elif number == 13:
            g.declared.append(_value(_message(value)))
    return g


def _model(buf: memoryview) -> _Graph:
    graph: _Graph | None = None
    opsets: dict[str, int] = {}
    for number, _wire, value in _fields(buf):
        if number == 7:
            graph = _graph(_message(value))
        elif number == 8:
            domain, version = "", 0
            for on, _ow, ov in _fields(_message(value)):
                if on == 1:
                    domain = _text(ov)
                elif on == 2 and isinstance(ov, int):
                    version = _int64(ov)
            opsets[domain] = version
        elif number == 20:
            raise ModelError("the model defines its own functions, which no heatmap model has")
    if graph is None:
        raise _Malformed("no graph")
    default = opsets.get("", opsets.get("ai.onnx"))
    if default not in OPSETS:
        raise ModelError(
            f"the graph imports opset {default} of the default domain, not one of "
            f"{OPSETS.start}-{OPSETS.stop - 1}"
        )
    return graph


def _shown(text: object) -> str:
    """A name from the file as a message shows it: quoted, escaped, cut short."""
    return f"'{printable(str(text), 60)}'"


def _dtype(code: int) -> str:
    return _DTYPE_NAMES.get(code, f"type {code}")
