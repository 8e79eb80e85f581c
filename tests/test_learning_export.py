"""The ONNX model: shipped beside the weights and equal to them, exported again, checked on load."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper, numpy_helper

from uav_planner.cli import main
from uav_planner.errors import ModelError
from uav_planner.geometry.raster import unet_image
from uav_planner.geometry.workspace import Query, Workspace
from uav_planner.heatmap.infer import HeatmapModel
from uav_planner.heatmap.registry import Weights
from uav_planner.learning.export import AGREEMENT, bundled_images, export_onnx
from uav_planner.learning.weights import load_model

ROOT = Path(__file__).resolve().parents[1]
MISSION = str(ROOT / "missions" / "bench" / "dense_1.json")


def test_the_shipped_model_is_the_shipped_weights() -> None:
    images = bundled_images()
    assert len(images) == 16
    onnx_model = HeatmapModel.load()
    torch_model = HeatmapModel.load(path=Weights.DEFAULT.path)
    worst = max(float(np.abs(onnx_model.predict(x) - torch_model.predict(x)).max()) for x in images)
    assert worst <= AGREEMENT


def test_export_model_writes_a_graph_that_plans(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], dense_ws: Workspace, dense_query: Query
) -> None:
    out = tmp_path / "own.onnx"
    assert main(["export-model", str(Weights.DEFAULT.path), "--out", str(out)]) == 0
    assert "agrees with torch" in capsys.readouterr().out
    image = unet_image(dense_ws, dense_query)
    own = HeatmapModel.load(path=out)
    assert own.runtime == "onnxruntime"
    assert np.abs(own.predict(image) - HeatmapModel.load().predict(image)).max() < 1e-6
    assert main(["plan", MISSION, "--planner", "neural-rrt-star", "--weights", str(out)]) == 0
    assert main(["export-model", str(Weights.DEFAULT.path), "--out", str(tmp_path / "x.pt")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "must end in .onnx" in err[0], err


def test_export_without_onnx_is_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "onnx", None)  # import onnx now raises ImportError
    out = tmp_path / "m.onnx"
    assert main(["export-model", str(Weights.DEFAULT.path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'pip install "uav-planner[train]"' in err[0], err
    assert not out.exists()


def test_an_export_that_disagrees_is_not_written(tmp_path: Path) -> None:
    out = tmp_path / "m.onnx"
    unusable = np.full((3, 224, 224), np.nan, dtype=np.float32)  # no agreement can be shown
    with pytest.raises(ModelError, match="differ from torch's"):
        export_onnx(out, load_model(Weights.DEFAULT.path), [unusable])
    assert not out.exists()


def _graph(tmp_path: Path, name: str, channels: int, op: str = "Conv") -> Path:
    """A one-node ONNX graph of a map image: itself (3 channels) or its channels' mean (1).

    The mean by a 1×1 convolution (an op of the U-Nets) or by ``op``.
    """
    x = helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, 224, 224])
    y = helper.make_tensor_value_info("out", TensorProto.FLOAT, [1, channels, 224, 224])
    third = numpy_helper.from_array(np.full((1, 3, 1, 1), 1 / 3, dtype=np.float32), "w")
    node = (
        helper.make_node("Identity", ["image"], ["out"])
        if channels == 3
        else helper.make_node("Conv", ["image", "w"], ["out"])
        if op == "Conv"
        else helper.make_node(op, ["image"], ["out"], keepdims=1, axes=[1])
    )
    graph = helper.make_graph([node], "g", [x], [y], initializer=[third] if op == "Conv" else [])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    path = tmp_path / name
    onnx.save(model, str(path))
    return path


def test_bad_onnx_files_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], dense_ws: Workspace, dense_query: Query
) -> None:
    truncated = tmp_path / "cut.onnx"
    truncated.write_bytes(Weights.DEFAULT.onnx_path.read_bytes()[:4000])
    wrong = _graph(tmp_path, "wrong.onnx", 3)
    averaged = _graph(tmp_path, "mean.onnx", 1)
    cases = [
        (tmp_path / "none.onnx", "no such model file"),
        (truncated, "not a loadable ONNX model"),
        (wrong, "not a heatmap model"),
        (_graph(tmp_path, "reduce.onnx", 1, "ReduceMean"), "not an op of a heatmap U-Net"),
    ]
    for path, what in cases:
        rc = main(["plan", MISSION, "--planner", "neural-rrt-star", "--weights", str(path)])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and what in err[0] and str(path) in err[0], err
    # Any graph of the U-Nets' ops with a heatmap model's interface is one: here the mean of the
    # image's channels.
    image = unet_image(dense_ws, dense_query)
    got = HeatmapModel.load(path=averaged).predict(image)
    assert np.allclose(got, image.mean(axis=0), atol=1e-6)


def test_a_damaged_shipped_model_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    copy = tmp_path / Weights.DEFAULT.value.onnx_file
    data = bytearray(Weights.DEFAULT.onnx_path.read_bytes())
    data[len(data) // 2] ^= 1
    copy.write_bytes(bytes(data))
    monkeypatch.setattr(
        "uav_planner.heatmap.registry.shipped_path", lambda folder, *parts: tmp_path / parts[-1]
    )
    with pytest.raises(ModelError, match=r"sha256 mismatch.*restore the shipped file"):
        HeatmapModel.load()
