"""Hostile ONNX models given with ``--weights``: refused in one line, before ONNX Runtime runs them.

Each model is built with the ``onnx`` package (test extra) the way an attacker would write one:
a Loop that never ends, a few hundred bytes that expand to gigabytes, names with terminal
escapes, heatmaps of the wrong type. Each is refused by the static graph check
(:mod:`uav_planner.heatmap.onnx_graph`) with exit 2 and one printable line.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper, numpy_helper

from uav_planner.cli import main
from uav_planner.errors import ModelError
from uav_planner.heatmap import onnx_graph, onnx_limits
from uav_planner.heatmap.infer import HeatmapModel
from uav_planner.heatmap.registry import Weights

ROOT = Path(__file__).resolve().parents[1]
MISSION = str(ROOT / "missions/bench/sparse_1.json")
IMAGE = [1, 3, 224, 224]
HEATMAP = [1, 1, 224, 224]
ESCAPES = "\x1b[2J\x1b]0;pwned\x07\nuav-planner plan: error: forged\r\u202e"


def _save(tmp_path: Path, name: str, graph: onnx.GraphProto, opset: int = 17) -> Path:
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", opset)])
    path = tmp_path / f"{name}.onnx"
    path.write_bytes(model.SerializeToString())
    return path


def _io(
    nodes: list[onnx.NodeProto],
    out: str = "heatmap",
    out_type: int = TensorProto.FLOAT,
    initializers: list[onnx.TensorProto] | None = None,
    image: str = "image",
) -> onnx.GraphProto:
    return helper.make_graph(
        nodes,
        "g",
        [helper.make_tensor_value_info(image, TensorProto.FLOAT, IMAGE)],
        [helper.make_tensor_value_info(out, out_type, HEATMAP)],
        initializer=initializers or [],
    )


def _const(
    name: str, values: list[int] | list[float], dtype: int = TensorProto.INT64
) -> onnx.NodeProto:
    t = helper.make_tensor(name + "_t", dtype, [len(values)], values)
    return helper.make_node("Constant", [], [name], value=t)


def _head(x: str = "image") -> list[onnx.NodeProto]:
    """A valid tail: a 1x1 conv to one channel and the sigmoid, from ``x`` (3 channels)."""
    return [
        helper.make_node("Conv", [x, "w"], ["logit"]),
        helper.make_node("Sigmoid", ["logit"], ["heatmap"]),
    ]


W = numpy_helper.from_array(np.full((1, 3, 1, 1), 0.1, dtype=np.float32), "w")


def _hostile(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    """Each hostile model and a fragment of its refusal."""
    out: dict[str, tuple[Path, str]] = {}
    # A Loop with no trip count and a condition that stays true: runs until killed.
    body = helper.make_graph(
        [
            helper.make_node("Identity", ["cond_in"], ["cond_out"]),
            helper.make_node("Identity", ["v_in"], ["v_out"]),
        ],
        "body",
        [
            helper.make_tensor_value_info("i", TensorProto.INT64, []),
            helper.make_tensor_value_info("cond_in", TensorProto.BOOL, []),
            helper.make_tensor_value_info("v_in", TensorProto.FLOAT, IMAGE),
        ],
        [
            helper.make_tensor_value_info("cond_out", TensorProto.BOOL, []),
            helper.make_tensor_value_info("v_out", TensorProto.FLOAT, IMAGE),
        ],
    )
    cond = helper.make_tensor("c", TensorProto.BOOL, [], [True])
    nodes = [
        helper.make_node("Constant", [], ["cond"], value=cond),
        helper.make_node("Loop", ["", "cond", "image"], ["x"], body=body),
        *_head("x"),
    ]
    out["loop"] = (_save(tmp_path, "loop", _io(nodes, initializers=[W])), "is op 'Loop'")
    # A few hundred bytes that expand the image 8 000 times (4.8 GB) and average it back.
    mean = helper.make_node("ReduceMean", ["big"], ["x"], axes=[0], keepdims=1)
    nodes = [_const("s", [8000, 3, 224, 224]), helper.make_node("Expand", ["image", "s"], ["big"])]
    nodes += [mean, *_head("x")]
    out["expand"] = (_save(tmp_path, "expand", _io(nodes, initializers=[W])), "'Expand'")
    nodes = [
        _const("s", [8000, 3, 224, 224]),
        helper.make_node("ConstantOfShape", ["s"], ["zeros"]),
        helper.make_node("Add", ["image", "zeros"], ["big"]),
        mean,
        *_head("x"),
    ]
    out["constantofshape"] = (
        _save(tmp_path, "cos", _io(nodes, initializers=[W])),
        "'ConstantOfShape'",
    )
    # The same expansion with allowed ops only: Resize up to 100 000 x 100 000, then back down.
    nodes = [
        _const("up", [1, 3, 100_000, 100_000]),
        helper.make_node("Resize", ["image", "", "", "up"], ["huge"], mode="nearest"),
        _const("down", IMAGE),
        helper.make_node("Resize", ["huge", "", "", "down"], ["x"], mode="nearest"),
        *_head("x"),
    ]
    out["resize"] = (_save(tmp_path, "resize", _io(nodes, initializers=[W])), "elements")
    # Many full-size convolutions: billions of multiply-adds from small weights.
    wide = numpy_helper.from_array(np.zeros((3, 3, 63, 63), dtype=np.float32), "wide")
    nodes = []
    x = "image"
    for k in range(200):
        nodes.append(helper.make_node("Conv", [x, "wide"], [f"c{k}"], pads=[31, 31, 31, 31]))
        x = f"c{k}"
    nodes += _head(x)
    out["macs"] = (_save(tmp_path, "macs", _io(nodes, initializers=[W, wide])), "multiply-adds")
    # Escapes in the input, output and op names; the output half the size, so refused.
    nodes = [
        helper.make_node("Conv", ["in" + ESCAPES, "w"], ["l"], strides=[2, 2]),
        helper.make_node("Sigmoid", ["l"], ["o" + ESCAPES]),
    ]
    graph = helper.make_graph(
        nodes,
        "g",
        [helper.make_tensor_value_info("in" + ESCAPES, TensorProto.FLOAT, IMAGE)],
        [helper.make_tensor_value_info("o" + ESCAPES, TensorProto.FLOAT, [1, 1, 112, 112])],
        initializer=[W],
    )
    out["names"] = (_save(tmp_path, "names", graph), "not one float32")
    nodes = [helper.make_node("Evil" + ESCAPES, ["image"], ["heatmap"], domain="x" + ESCAPES)]
    out["op name"] = (_save(tmp_path, "opname", _io(nodes)), "not an op of a heatmap U-Net")
    # Heatmaps of the wrong type: the sigmoid cast to int64, bool or string.
    for dtype in (TensorProto.INT64, TensorProto.BOOL, TensorProto.STRING):
        name = TensorProto.DataType.Name(dtype).lower()
        nodes = [
            helper.make_node("Conv", ["image", "w"], ["logit"]),
            helper.make_node("Sigmoid", ["logit"], ["p"]),
            helper.make_node("Cast", ["p"], ["heatmap"], to=dtype),
        ]
        graph = _io(nodes, out_type=dtype, initializers=[W])
        out[name] = (_save(tmp_path, name, graph), "not one float32")
    # A float32 heatmap declared, an int64 one made: Shape of the image, sliced and tiled.
    nodes = [helper.make_node("Shape", ["image"], ["heatmap"])]
    out["int64 made"] = (_save(tmp_path, "made", _io(nodes)), "is int64 [4]")
    # Data outside the file: ONNX Runtime would read any file the path names.
    ext = numpy_helper.from_array(np.zeros((1, 3, 1, 1), dtype=np.float32), "w")
    ext.ClearField("raw_data")
    ext.data_location = TensorProto.EXTERNAL
    ext.external_data.add(key="location", value="/etc/passwd")
    out["external"] = (_save(tmp_path, "ext", _io(_head(), initializers=[ext])), "external data")
    # Not protobuf at all, and an opset this check does not know.
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"\xff" * 64)
    out["junk"] = (junk, "not a loadable ONNX model")
    out["opset"] = (_save(tmp_path, "opset", _io(_head(), initializers=[W]), opset=9), "opset 9")
    return out


def test_the_shipped_models_pass_the_graph_check() -> None:
    _, cost = onnx_graph.read_model(Weights.DEFAULT.onnx_path)
    assert cost.nodes == 89 and cost.conv_macs < onnx_limits.MAX_CONV_MACS // 100
    assert cost.constant_bytes == 5_783_844


def test_a_small_valid_graph_loads_and_predicts(tmp_path: Path) -> None:
    model = HeatmapModel.load(path=_save(tmp_path, "ok", _io(_head(), initializers=[W])))
    image = np.random.default_rng(0).random((3, 224, 224), dtype=np.float32)
    p = model.predict(image)
    assert p.shape == (224, 224) and p.dtype == np.float32
    assert np.allclose(p, 1 / (1 + np.exp(-0.1 * image.sum(axis=0))), atol=1e-5)


@pytest.mark.parametrize(
    "case",
    [
        "loop",
        "constantofshape",
        "expand",
        "resize",
        "macs",
        "names",
        "op name",
        "int64",
        "bool",
        "string",
        "int64 made",
        "external",
        "junk",
        "opset",
    ],
)
def test_hostile_models_are_refused_in_one_printable_line(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, what = _hostile(tmp_path)[case]
    rc = main(
        [
            "plan",
            MISSION,
            "--planner",
            "neural-rrt-star",
            "--weights",
            str(path),
            "--time-budget",
            "1",
        ]
    )
    err = capsys.readouterr().err
    lines = err.strip("\n").split("\n")
    assert rc == 2 and len(lines) == 1 and what in lines[0], err
    assert lines[0].isprintable(), repr(lines[0])
    assert "\x1b" not in err and "\r" not in err


def test_escapes_in_names_are_shown_escaped(tmp_path: Path) -> None:
    path, _ = _hostile(tmp_path)["op name"]
    with pytest.raises(ModelError) as e:
        HeatmapModel.load(path=path)
    assert "Evil\\x1b[2J\\x1b]0;pwned\\x07" in str(e.value) and str(e.value).isprintable()


def test_a_fifo_or_folder_is_not_read_as_a_model(tmp_path: Path) -> None:
    fifo = tmp_path / "m.onnx"
    os.mkfifo(fifo)
    with pytest.raises(ModelError, match="not a regular file"):
        onnx_graph.read_model(fifo)


def test_every_allowed_op_is_walked_as_onnx_runtime_runs_it(tmp_path: Path) -> None:
    """A graph of every op in the allow-list (the ResNet-50 U-Net's extras included) loads."""
    w2 = numpy_helper.from_array(np.full((4, 3, 3, 3), 0.01, dtype=np.float32), "w2")
    w1 = numpy_helper.from_array(np.full((1, 7, 1, 1), 0.1, dtype=np.float32), "w1")
    b = numpy_helper.from_array(np.zeros(4, dtype=np.float32), "b")
    nodes = [
        helper.make_node("Conv", ["image", "w2", "b"], ["c"], strides=[2, 2], pads=[1, 1, 1, 1]),
        helper.make_node("Relu", ["c"], ["r"]),
        helper.make_node(
            "MaxPool", ["r"], ["m"], kernel_shape=[3, 3], strides=[2, 2], pads=[1, 1, 1, 1]
        ),
        helper.make_node("Identity", ["m"], ["i"]),
        helper.make_node("Add", ["i", "m"], ["a"]),
        helper.make_node("Shape", ["image"], ["s"]),
        _const("zero", [0]),
        _const("two", [2]),
        helper.make_node("Slice", ["s", "zero", "two", "zero"], ["nc"]),
        _const("hw", [224, 224]),
        helper.make_node("Concat", ["nc", "hw"], ["size"], axis=0),
        _const("sz4", [1, 4, 224, 224]),
        helper.make_node("Resize", ["a", "", "", "sz4"], ["up"], mode="linear"),
        helper.make_node("Concat", ["up", "image"], ["cat"], axis=1),
        helper.make_node("Conv", ["cat", "w1"], ["logit"]),
        helper.make_node("Sigmoid", ["logit"], ["heatmap"]),
    ]
    path = _save(tmp_path, "all", _io(nodes, initializers=[w2, w1, b]))
    _, cost = onnx_graph.read_model(path)
    assert cost.nodes == len(nodes)
    assert cost.conv_macs == 4 * 112 * 112 * 27 + 224 * 224 * 7
    image = np.random.default_rng(1).random((3, 224, 224), dtype=np.float32)
    assert HeatmapModel.load(path=path).predict(image).shape == (224, 224)
