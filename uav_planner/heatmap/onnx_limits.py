"""What a heatmap model's ONNX graph may be: the limits, the ops, the types and the attributes.

:mod:`.onnx_graph` checks a file against them; the numbers are sized by the U-Nets that
``uav-planner export-model`` writes, with room to spare.
"""

from __future__ import annotations

from ..geometry.raster import GRID_SIZE

MAX_MODEL_BYTES = 512 * 2**20
"""Largest ``.onnx`` file read, bytes (512 MiB; the ResNet-50 U-Net is 127 MB)."""

MAX_INITIALIZER_BYTES = 256 * 2**20
"""Most bytes of constants (initializers and Constant nodes) a graph may hold (256 MiB)."""

MAX_TENSOR_ELEMENTS = 2**24
"""Most elements of one tensor (16.8 M, 64 MiB of float32; the largest of the compact U-Net has
0.45 M, of the ResNet-50 U-Net 7.1 M)."""

MAX_ACTIVATION_ELEMENTS = 2**27
"""Most elements of all the graph's tensors together (512 MiB of float32; the compact U-Net makes
3.3 M, the ResNet-50 U-Net 34 M)."""

MAX_CONV_MACS = 4 * 10**10
"""Most multiply-adds of the convolutions of one pass (compact U-Net 0.31 G, ResNet-50 U-Net 7.3 G)."""

MAX_NODES = 10_000
"""Most nodes in a graph (the ResNet-50 U-Net has 223)."""

ALLOWED_OPS = frozenset(
    {"Constant", "Conv", "Relu", "Concat", "Shape", "Slice", "Resize", "Sigmoid"}  # compact
    | {"Add", "MaxPool", "Identity"}  # and the ResNet-50 encoder's
)
"""Op types of the U-Nets that ``uav-planner export-model`` writes (default domain)."""

OPSETS = range(11, 22)
"""Default-domain opset versions whose Resize, Slice and Shape rules are the ones applied here."""

INPUT_SHAPE = (1, 3, GRID_SIZE, GRID_SIZE)
"""The graph's input: one map image."""

OUTPUT_SHAPE = (1, 1, GRID_SIZE, GRID_SIZE)
"""The graph's output: one map of path probabilities."""

FLOAT, INT64 = 1, 7
"""TensorProto.DataType values allowed: float32 and int64."""

_DTYPE_NAMES = {
    1: "float32", 2: "uint8", 3: "int8", 4: "uint16", 5: "int16", 6: "int32", 7: "int64",
    8: "string", 9: "bool", 10: "float16", 11: "float64", 12: "uint32", 13: "uint64",
    14: "complex64", 15: "complex128", 16: "bfloat16",
}  # fmt: skip
_ITEMSIZE = {FLOAT: 4, INT64: 8}
_MAX_VALUE_ELEMENTS = 64
"""Constants up to this size keep their values (shape arithmetic: Slice bounds, Resize sizes)."""

_ATTRIBUTES = {
    "Constant": {"value"},
    "Conv": {"kernel_shape", "strides", "pads", "dilations", "group", "auto_pad"},
    "MaxPool": {"kernel_shape", "strides", "pads", "dilations", "ceil_mode", "auto_pad",
                "storage_order"},
    "Concat": {"axis"},
    "Shape": {"start", "end"},
    "Resize": {"coordinate_transformation_mode", "cubic_coeff_a", "mode", "nearest_mode",
               "exclude_outside", "extrapolation_value"},
}  # fmt: skip
"""Attributes each op may carry (others, such as Resize's ``axes``, change the shape rule)."""
